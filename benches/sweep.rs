//! Parallel sweep scaling: 16 paper-scenario runs with `--jobs 2` against
//! `--jobs 1` (the target: at most 0.55× the serial time on 2 cores).
//!
//! `cargo bench --bench sweep`. A plain timing loop, not criterion: each
//! sweep takes seconds. The runs are the 20 s paper task on the Rapier
//! plant (the sweep default) over a grid of 16 surface stiffnesses and λ;
//! `ADPSIM_BENCH_PLANT=analytic` uses the analytic plant,
//! `ADPSIM_BENCH_REPEATS=n` (default 1) repeats each sweep and keeps the
//! fastest. Prints wall times, the ratio and the machine's core count.

use adpsim::app::sweep::{run_sweep, SweepFile, SweepOptions};
use adpsim::sim::CancelToken;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

fn main() {
    let plant = std::env::var("ADPSIM_BENCH_PLANT").unwrap_or_else(|_| "rapier".into());
    let repeats: usize = std::env::var("ADPSIM_BENCH_REPEATS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1)
        .max(1);
    let file: SweepFile = toml::from_str(&format!(
        r#"
        name = "bench"
        plant = "{plant}"
        [grid]
        "surface.stiffness" = [0.5, 1.0, 2.0, 5.0]
        "controller.lambda" = [5.0, 8.0, 10.0, 15.0]
        "#
    ))
    .expect("sweep file");
    let n = file.plan().expect("plan").len();
    let cores = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    println!("{n} runs of the 20 s paper scenario on the {plant} plant; {cores} cores");
    let stop = AtomicBool::new(false);
    let time = |jobs: usize| {
        let mut best = f64::INFINITY;
        for rep in 0..repeats {
            let out = std::env::temp_dir().join(format!(
                "adpsim-bench-sweep-{}-{jobs}-{rep}",
                std::process::id()
            ));
            let _ = std::fs::remove_dir_all(&out);
            let t0 = Instant::now();
            let o = run_sweep(
                &file,
                &out,
                SweepOptions {
                    jobs,
                    shard: (0, 1),
                    progress_bar: false,
                },
                &stop,
                &CancelToken::new(),
            )
            .expect("sweep");
            let dt = t0.elapsed().as_secs_f64();
            assert_eq!(o.executed, n);
            let _ = std::fs::remove_dir_all(&out);
            best = best.min(dt);
        }
        println!(
            "--jobs {jobs}: {best:.2} s ({:.3} s per run)",
            best / n as f64
        );
        best
    };
    let t1 = time(1);
    let t2 = time(2);
    println!(
        "ratio jobs 2 / jobs 1 = {:.3} (target ≤ 0.55; speed-up {:.2}×)",
        t2 / t1,
        t1 / t2
    );
}
