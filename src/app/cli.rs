//! The command-line grammar (clap) and the dispatch to the commands.

use super::{compare, inspect, output, reproduce, run, sweep, AppError};
use crate::control::admittance::GainChoice;
use crate::plant::PlantKind;
use crate::scenario::Scenario;
use crate::setup::resolve_urdf_with_options;
use crate::sim::CancelToken;
use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "adpsim",
    version,
    about = "Simulation testbed for ADP-enhanced admittance control (Zhan, Huang, Yang 2021)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print what the model believes at one state, as JSON.
    Inspect {
        /// URDF file, or a built-in arm name (two_link_planar, three_link_planar, arm7 with --tip tool).
        urdf: String,
        /// End the chain at this link (a tree's branches off the path are locked).
        #[arg(long)]
        tip: Option<String>,
        /// Joint angles, rad, comma-separated (default: the zero pose).
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        q: Option<Vec<f64>>,
        /// Joint rates, rad/s, comma-separated (default: zero).
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        qd: Option<Vec<f64>>,
        /// Repair a non-physical link inertia to the nearest physical one, with a warning, instead of refusing the URDF (robot.balance_inertia).
        #[arg(long)]
        balance_inertia: bool,
    },
    /// Open-loop torque profile on both plants, no contact; prints how far apart they are.
    Demo {
        /// Scenario file (default: the built-in paper scenario).
        scenario: Option<PathBuf>,
        /// Override a scenario value: section.key=value (repeatable).
        #[arg(long = "set", value_name = "SECTION.KEY=VALUE")]
        set: Vec<String>,
        /// Simulated seconds (default 2).
        #[arg(long, default_value_t = 2.0)]
        duration: f64,
        /// Output folder (default runs/demo/).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Replace an earlier run's files in the output folder.
        #[arg(long)]
        force: bool,
    },
    /// Run one scenario on one plant; writes timeseries.csv, weights.csv, summary.json and plots.
    Run {
        /// Scenario file (default: the built-in paper scenario).
        scenario: Option<PathBuf>,
        /// Which plant.
        #[arg(long, value_enum, default_value = "rapier")]
        plant: PlantKind,
        /// Which gain K_e the trajectory modifier uses (overrides admittance.gain).
        #[arg(long, value_enum)]
        ke: Option<GainChoice>,
        /// Override a scenario value: section.key=value (repeatable).
        #[arg(long = "set", value_name = "SECTION.KEY=VALUE")]
        set: Vec<String>,
        /// Write every k-th control step to timeseries.csv (overrides output.log_every).
        #[arg(long)]
        log_every: Option<usize>,
        /// Render PNG frames into frames/ ([render] section: size, rate, camera).
        #[arg(long)]
        render: bool,
        /// Write video.mp4 (H.264); without --render no PNGs are kept.
        #[arg(long)]
        video: bool,
        /// Start the frames and the video at simulated time T, s (in [0, timing.duration));
        /// the paper run first touches the surface at 4.2 s.
        #[arg(long, value_name = "T", allow_hyphen_values = true)]
        video_from: Option<f64>,
        /// Output folder (default runs/<name>/).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Replace an earlier run's files in the output folder.
        #[arg(long)]
        force: bool,
        /// Exit with 2 when the run completed but failed its task (contact not
        /// held at the end, torques saturated more than 5 % of the time, the
        /// torque command chattering over the final 5 s, or, with
        /// `robot.link_collisions`, a link touched the surface).
        #[arg(long)]
        strict: bool,
    },
    /// Run the same scenario on both plants and compare them.
    Compare {
        /// Scenario file (default: the built-in paper scenario).
        scenario: Option<PathBuf>,
        /// Override a scenario value: section.key=value (repeatable).
        #[arg(long = "set", value_name = "SECTION.KEY=VALUE")]
        set: Vec<String>,
        /// Output folder (default runs/<name>-compare/).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Replace an earlier run's files in the output folder.
        #[arg(long)]
        force: bool,
    },
    /// The main job: learn K_e^pro, run the task with K_e^opt and K_e^pro, write the paper's figures and report.md.
    Reproduce {
        /// Scenario file (default: the built-in paper scenario).
        scenario: Option<PathBuf>,
        /// Override a scenario value: section.key=value (repeatable).
        #[arg(long = "set", value_name = "SECTION.KEY=VALUE")]
        set: Vec<String>,
        /// Which plant (default: the physics engine).
        #[arg(long, value_enum, default_value = "rapier")]
        plant: PlantKind,
        /// Output folder (default runs/reproduce/).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Replace an earlier run's files in the output folder.
        #[arg(long)]
        force: bool,
        /// Skip the video of the K_e^opt run.
        #[arg(long)]
        no_video: bool,
    },
    /// Run a parameter sweep in parallel; writes sweep.csv, sweep.png and one summary per run.
    Sweep {
        /// Sweep file (`--example` prints a commented one).
        #[arg(required_unless_present = "example")]
        sweep: Option<PathBuf>,
        /// Print a commented example sweep file and exit.
        #[arg(long)]
        example: bool,
        /// Parallel runs (default: all cores).
        #[arg(long)]
        jobs: Option<usize>,
        /// Run only every N-th run starting at K, as K/N (for array jobs).
        #[arg(long, value_name = "K/N")]
        shard: Option<String>,
        /// Output folder (default runs/sweep-<name>/). Runs already complete there are skipped.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Join the sweep.csv of shard folders into one.
    Merge {
        /// Shard output folders.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Output folder for the merged sweep.csv.
        #[arg(long)]
        out: PathBuf,
        /// Write what is there even when runs of the sweep are missing.
        #[arg(long)]
        partial: bool,
    },
    /// Print the default scenario (the paper's values) as TOML, every key with its meaning, unit, default and range.
    Scenario,
}

/// `--video-from T`: a time in `[0, duration)`, with `--video` or
/// `--render`; 0 without the flag.
fn check_video_from(from: Option<f64>, rendering: bool, duration: f64) -> Result<f64, AppError> {
    let Some(t) = from else {
        return Ok(0.0);
    };
    if !rendering {
        return Err(AppError::Usage(format!(
            "--video-from {t}: there is no video or frames to start; add --video or --render"
        )));
    }
    if !(t.is_finite() && t >= 0.0 && t < duration) {
        return Err(AppError::Usage(format!(
            "--video-from {t}: must be a time in [0, {duration}) s, within the run (timing.duration = {duration} s)"
        )));
    }
    Ok(t)
}

/// The start of the stderr line printed once the Ctrl-C handler is in place
/// (scripts and tests wait for it before they send SIGINT).
pub const CTRL_C_READY: &str = "Ctrl-C";

/// Parse the command line, run the command, print its summary; the exit
/// code says how it went (0 done, 1 failed, 130 interrupted).
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    match dispatch(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn dispatch(cli: Cli) -> Result<ExitCode, AppError> {
    let cancel = CancelToken::new();
    match cli.command {
        Command::Inspect {
            urdf,
            tip,
            q,
            qd,
            balance_inertia,
        } => {
            let options = crate::model::UrdfOptions {
                tip,
                packages: crate::model::PackagePaths::from_env(Vec::new()),
                balance_inertia,
            };
            let model = resolve_urdf_with_options(&urdf, &options)?;
            for w in &model.inertia_warnings {
                eprintln!("warning: {w}");
            }
            let report = inspect::inspect(&model, q, qd)?;
            println!("{}", serde_json::to_string_pretty(&report)?);
            Ok(ExitCode::SUCCESS)
        }
        Command::Demo {
            scenario,
            mut set,
            duration,
            out,
            force,
        } => {
            set.push(format!("timing.duration={duration}"));
            let s = Scenario::load(scenario.as_deref(), &set)?;
            let out = out.unwrap_or_else(|| PathBuf::from("runs/demo"));
            output::claim_folder(&out, force)?;
            let cmp = compare::demo(&s, &out, &cancel)?;
            println!(
                "open-loop demo: {:.1} s at {} ms control period, no contact",
                cmp.duration_s,
                cmp.control_period_s * 1e3
            );
            for p in &cmp.plants {
                println!(
                    "  {:<9} {} steps in {:.3} s wall ({:.0}x real time), q(T) = {:?}{}",
                    p.plant,
                    p.steps,
                    p.wall_time_s,
                    p.real_time_factor,
                    p.q_final
                        .iter()
                        .map(|v| format!("{v:.5}"))
                        .collect::<Vec<_>>(),
                    p.stop_reason
                        .as_ref()
                        .map(|r| format!(" STOPPED: {r}"))
                        .unwrap_or_default()
                );
            }
            println!(
                "  joint-angle difference rapier vs analytic: max {:.3e} rad, RMS {:.3e} rad",
                cmp.max_joint_angle_difference_rad, cmp.rms_joint_angle_difference_rad
            );
            println!("  wrote {}", out.display());
            Ok(if cmp.plants.iter().all(|p| p.completed) {
                ExitCode::SUCCESS
            } else {
                ExitCode::FAILURE
            })
        }
        Command::Run {
            scenario,
            plant,
            ke,
            mut set,
            log_every,
            render,
            video,
            video_from,
            out,
            force,
            strict,
        } => {
            if let Some(k) = ke {
                set.push(format!("admittance.gain=\"{}\"", k.as_str()));
            }
            if let Some(k) = log_every {
                set.push(format!("output.log_every={k}"));
            }
            let s = Scenario::load(scenario.as_deref(), &set)?;
            let from = check_video_from(video_from, render || video, s.timing.duration)?;
            let out = out.unwrap_or_else(|| PathBuf::from("runs").join(&s.name));
            output::claim_folder(&out, force)?;
            let token = cancel.clone();
            if ctrlc::set_handler(move || {
                // Once: a second Ctrl-C finds the run already stopping.
                if !token.is_cancelled() {
                    eprintln!("interrupted: stopping the run and writing what it recorded");
                }
                token.cancel();
            })
            .is_ok()
            {
                eprintln!("{CTRL_C_READY} stops the run and keeps what it recorded");
            }
            let summary = run::run(
                &s,
                plant,
                &out,
                run::RenderRequest {
                    frames: render,
                    video,
                    from,
                },
                &cancel,
            )?;
            print!("{}", run::describe(&summary));
            println!("  wrote {}", out.display());
            // Any check of the verdict failed: the task was not done.
            let task_failed = !summary.verdict.passed;
            Ok(if summary.completed && strict && task_failed {
                ExitCode::from(2)
            } else if summary.completed {
                ExitCode::SUCCESS
            } else if cancel.is_cancelled() {
                ExitCode::from(130)
            } else {
                ExitCode::FAILURE
            })
        }
        Command::Compare {
            scenario,
            set,
            out,
            force,
        } => {
            let s = Scenario::load(scenario.as_deref(), &set)?;
            let out =
                out.unwrap_or_else(|| PathBuf::from("runs").join(format!("{}-compare", s.name)));
            output::claim_folder(&out, force)?;
            let cmp = compare::compare(&s, &out, &cancel)?;
            for p in &cmp.plants {
                print!("{}", run::describe(p));
            }
            println!(
                "joint-angle difference rapier vs analytic: max {:.3e} rad, RMS {:.3e} rad",
                cmp.max_joint_angle_difference_rad, cmp.rms_joint_angle_difference_rad
            );
            println!("  wrote {}", out.display());
            Ok(if cmp.plants.iter().all(|p| p.completed) {
                ExitCode::SUCCESS
            } else {
                ExitCode::FAILURE
            })
        }
        Command::Reproduce {
            scenario,
            set,
            plant,
            out,
            force,
            no_video,
        } => {
            let s = Scenario::load(scenario.as_deref(), &set)?;
            let out = out.unwrap_or_else(|| PathBuf::from("runs/reproduce"));
            output::claim_folder(&out, force)?;
            let rep = reproduce::reproduce(&s, plant, &out, !no_video, &cancel)?;
            println!(
                "reproduction of Sec. 4.2 on the {} plant ({:.1} s wall):",
                rep.plant, rep.wall_time_s
            );
            for c in &rep.claims {
                println!(
                    "  [{}] {}: {}",
                    if c.holds { "holds" } else { "FAILS" },
                    c.claim,
                    c.measured
                );
            }
            println!(
                "  wrote {} (report.md, fig4_tracking.png, fig5_control.png, fig6_gains.png{})",
                out.display(),
                if no_video { "" } else { ", video.mp4" }
            );
            Ok(ExitCode::SUCCESS)
        }
        Command::Sweep {
            sweep,
            example,
            jobs,
            shard,
            out,
        } => {
            if example {
                print!("{}", sweep::EXAMPLE);
                return Ok(ExitCode::SUCCESS);
            }
            let Some(sweep) = sweep else {
                return Err(AppError::Usage("give a sweep file, or --example".into()));
            };
            use std::io::IsTerminal;
            use sweep::{run_sweep, SweepFile, SweepOptions};
            let file = SweepFile::load(&sweep)?;
            let shard = match shard {
                None => (0, 1),
                Some(s) => {
                    let bad =
                        || AppError::Usage(format!("--shard {s}: expected K/N with 0 ≤ K < N"));
                    let (k, n) = s.split_once('/').ok_or_else(bad)?;
                    let (k, n): (usize, usize) = (
                        k.trim().parse().map_err(|_| bad())?,
                        n.trim().parse().map_err(|_| bad())?,
                    );
                    if n == 0 || k >= n {
                        return Err(bad());
                    }
                    (k, n)
                }
            };
            let out =
                out.unwrap_or_else(|| PathBuf::from("runs").join(format!("sweep-{}", file.name)));
            let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
            let flag = stop.clone();
            let token = cancel.clone();
            if ctrlc::set_handler(move || {
                if flag.swap(true, std::sync::atomic::Ordering::Relaxed) {
                    eprintln!("interrupted again: stopping the runs in progress too (they will rerun on resume)");
                    token.cancel();
                } else {
                    eprintln!("interrupted: finishing the runs in progress, starting no new ones (Ctrl-C again stops them too)");
                }
            })
            .is_ok()
            {
                eprintln!("{CTRL_C_READY} finishes the runs in progress and starts no new ones; twice stops them too");
            }
            if jobs == Some(0) {
                return Err(AppError::Usage(
                    "--jobs 0: at least one run must go at a time".into(),
                ));
            }
            let jobs = jobs.unwrap_or_else(|| {
                std::thread::available_parallelism()
                    .map(|n| n.get())
                    .unwrap_or(1)
            });
            let opts = SweepOptions {
                jobs,
                shard,
                progress_bar: std::io::stderr().is_terminal(),
            };
            let t0 = std::time::Instant::now();
            let o = run_sweep(&file, &out, opts, &stop, &cancel)?;
            let failed = o
                .rows
                .iter()
                .filter(|r| r.status != sweep::RunStatus::Ok)
                .count();
            println!(
                "sweep `{}`: {} runs in this shard ({} run now, {} already complete, {} not ok) in {:.1} s with {jobs} jobs",
                file.name,
                o.rows.len(),
                o.executed,
                o.skipped,
                failed,
                t0.elapsed().as_secs_f64()
            );
            if o.stale > 0 {
                println!(
                    "  {} runs in the folder had another scenario (the sweep file or its base changed) and ran again",
                    o.stale
                );
            }
            println!("  wrote {}", out.join("sweep.csv").display());
            Ok(if o.interrupted {
                ExitCode::from(130)
            } else {
                ExitCode::SUCCESS
            })
        }
        Command::Merge { dirs, out, partial } => {
            let m = sweep::merge(&dirs, &out, partial)?;
            println!(
                "merged {} runs from {} folders into {}",
                m.rows,
                dirs.len(),
                out.join("sweep.csv").display()
            );
            if !m.missing.is_empty() {
                println!("  {} runs missing (--partial)", m.missing.len());
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Scenario => {
            print!("{}", crate::scenario::commented_toml());
            Ok(ExitCode::SUCCESS)
        }
    }
}
