//! Peak memory of runs of growing length (issue "Runs of any length in
//! constant memory"): the paper scenario on the analytic plant, plots on,
//! at 20 s, 200 s and 2000 s, each `adpsim run` a fresh process; prints
//! peak resident memory and wall time per simulated second.
//!
//! `cargo bench --bench memory` (add `-- 20 200` for other durations, s).
//! Every row is written (1.2 GB of `timeseries.csv` at 2000 s, in the
//! system's temporary folder, removed after), then the durations again
//! with `--log-every 10`.

use std::path::Path;
use std::process::Command;
use std::time::Instant;

/// Peak resident memory of the children waited for so far, bytes.
fn children_peak_rss() -> u64 {
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: `u` is a valid, writable rusage.
    let rc = unsafe { libc::getrusage(libc::RUSAGE_CHILDREN, &mut u) };
    assert_eq!(rc, 0, "getrusage failed");
    u.ru_maxrss as u64 * 1024 // Linux reports kB
}

/// Run one `adpsim run` in a fresh intermediate process (this bench again,
/// with `--measure`), so that its peak is its own.
fn measure(duration: f64, log_every: usize, out: &Path) -> (u64, f64) {
    let exe = std::env::current_exe().unwrap();
    let o = Command::new(exe)
        .args([
            "--measure",
            &duration.to_string(),
            &log_every.to_string(),
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    let mut it = text.split_whitespace();
    let peak: u64 = it.next().unwrap().parse().unwrap();
    let wall: f64 = it.next().unwrap().parse().unwrap();
    (peak, wall)
}

fn child(duration: &str, log_every: &str, out: &str) {
    let _ = std::fs::remove_dir_all(out);
    let start = Instant::now();
    let st = Command::new(env!("CARGO_BIN_EXE_adpsim"))
        .args([
            "run",
            "--plant",
            "analytic",
            "--out",
            out,
            "--set",
            &format!("timing.duration={duration}"),
            "--log-every",
            log_every,
        ])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .unwrap();
    assert!(st.success(), "adpsim run failed");
    let wall = start.elapsed().as_secs_f64();
    println!("{} {wall}", children_peak_rss());
    let _ = std::fs::remove_dir_all(out);
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().map(String::as_str) == Some("--measure") {
        return child(&args[1], &args[2], &args[3]);
    }
    let mut durations: Vec<f64> = args.iter().filter_map(|a| a.parse().ok()).collect();
    if durations.is_empty() {
        durations = vec![20.0, 200.0, 2000.0];
    }
    let out = std::env::temp_dir().join(format!("adpsim-bench-memory-{}", std::process::id()));
    println!("adpsim run, paper scenario, analytic plant, plots on");
    println!(
        "{:>10} {:>10} {:>14} {:>12} {:>16}",
        "duration_s", "log_every", "peak_rss_MB", "wall_s", "wall_per_sim_s_ms"
    );
    let runs: Vec<(f64, usize)> = [1, 10]
        .iter()
        .flat_map(|&every| durations.iter().map(move |&d| (d, every)))
        .collect();
    for (d, every) in runs {
        let (peak, wall) = measure(d, every, &out);
        println!(
            "{d:>10} {every:>10} {:>14.1} {wall:>12.2} {:>16.3}",
            peak as f64 / 1e6,
            wall / d * 1e3
        );
    }
}
