//! `vtools`: the native command line. Parses arguments, calls the library, prints.

use clap::{Parser, Subcommand};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use vtools::{catalog, data, simulate, PhysicsConfig};

#[derive(Parser)]
#[command(name = "vtools", version, about = "Virtual Tools: levels, physics, the SSUP model")]
struct Cli {
    /// Physics settings (JSON, any subset of the fields of PhysicsConfig) to use instead of
    /// the defaults.
    #[arg(long, global = true, value_name = "FILE")]
    physics: Option<PathBuf>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// List the built-in levels with their group and matched pair.
    Levels {
        #[arg(long)]
        json: bool,
    },
    /// Place one tool and print the outcome as JSON.
    Run {
        level: String,
        tool: String,
        #[arg(allow_hyphen_values = true)]
        x: f64,
        #[arg(allow_hyphen_values = true)]
        y: f64,
        /// Write the trajectory of every dynamic body (JSON) here.
        #[arg(long, value_name = "FILE")]
        trajectory: Option<PathBuf>,
        /// Record every N physics steps (11 = once per 0.1 s tick).
        #[arg(long, default_value_t = 11)]
        every: u32,
    },
    /// Replay recorded placements and report agreement with their recorded outcome.
    Replay {
        #[arg(long, value_name = "CSV")]
        placements: PathBuf,
        #[arg(long)]
        json: bool,
        /// Write the placements whose outcome differs (CSV) here.
        #[arg(long, value_name = "FILE")]
        disagreements: Option<PathBuf>,
    },
    /// Time simulations of recorded placements (one thread).
    Bench {
        #[arg(long, value_name = "CSV")]
        placements: Option<PathBuf>,
        #[arg(long, default_value_t = 15)]
        per_level: usize,
        #[arg(long)]
        json: bool,
    },
    /// Place each tool at every point of a grid; report valid placements and solve rates.
    Grid {
        #[arg(default_value = "all")]
        level: String,
        #[arg(long, default_value_t = 10.0)]
        step: f64,
        #[arg(long)]
        json: bool,
    },
}

/// The published human placements, found relative to the crate.
fn default_placements() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/humans_original.csv")
}

fn read(path: &Path) -> Result<String, String> {
    std::fs::read_to_string(path).map_err(|e| format!("cannot read {}: {e}", path.display()))
}

fn write(path: &Path, text: &str) -> Result<(), String> {
    std::fs::write(path, text).map_err(|e| format!("cannot write {}: {e}", path.display()))
}

fn physics(cli: &Cli) -> Result<PhysicsConfig, String> {
    match &cli.physics {
        None => Ok(PhysicsConfig::default()),
        Some(p) => serde_json::from_str(&read(p)?).map_err(|e| format!("{}: {e}", p.display())),
    }
}

fn pct(x: Option<f64>) -> String {
    x.map(|v| format!("{:5.1}%", 100.0 * v)).unwrap_or_else(|| "    -".into())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(&cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("vtools: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run(cli: &Cli) -> Result<(), String> {
    let cfg = physics(cli)?;
    match &cli.command {
        Command::Levels { json } => {
            if *json {
                println!("{}", serde_json::to_string(catalog::ENTRIES).map_err(|e| e.to_string())?);
            } else {
                for e in catalog::ENTRIES {
                    println!("{:<14} {:<11} {}", e.id, e.group.as_str(), e.pair.unwrap_or("-"));
                }
            }
        }
        Command::Run { level, tool, x, y, trajectory, every } => {
            let lv = catalog::load(level).map_err(|e| e.to_string())?;
            if lv.tool(tool).is_none() {
                return Err(format!("unknown tool '{tool}' (level {level} has {})", lv.tool_names().join(", ")));
            }
            let action = simulate::Action::new(tool.clone(), *x, *y);
            let (outcome, traj) = simulate::simulate_recorded(&lv, Some(&action), &cfg, *every);
            if let Some(path) = trajectory {
                let doc = serde_json::json!({
                    "level": level, "tool": tool, "x": x, "y": y,
                    "outcome": outcome, "digest": traj.digest(), "trajectory": traj,
                });
                write(path, &doc.to_string())?;
            }
            let doc = serde_json::json!({
                "level": level, "tool": tool, "x": x, "y": y, "outcome": outcome, "digest": traj.digest(),
            });
            println!("{doc}");
        }
        Command::Replay { placements, json, disagreements } => {
            let rows = data::read_placements(&placements.display().to_string(), &read(placements)?)
                .map_err(|e| e.to_string())?;
            let rep = vtools::replay::replay(&rows, &cfg).map_err(|e| format!("{}: {e}", placements.display()))?;
            println!(
                "{:<14} {:>6} {:>7} {:>9} {:>9} {:>8}",
                "level", "rows", "agree", "succ->succ", "fail->fail", "robust"
            );
            let line = |name: &str, a: &vtools::replay::Agreement| {
                println!(
                    "{:<14} {:>6} {:>7} {:>9} {:>9} {:>8}",
                    name,
                    a.total,
                    pct(a.rate()),
                    pct(a.success_rate()),
                    pct(a.fail_rate()),
                    pct(a.robust_rate())
                )
            };
            for (k, a) in &rep.levels {
                line(k, a);
            }
            line("ALL", &rep.overall);
            if let Some(path) = disagreements {
                let mut s = String::from("line,ID,Trial,AttemptNum,Tool,PosX,PosY,SuccessPlace,Robust,Ours,Time\n");
                for d in &rep.disagreements {
                    let r = &d.row;
                    let ours = match &d.ours.status {
                        simulate::Status::Solved => "True".to_string(),
                        simulate::Status::NotSolved => "False".to_string(),
                        simulate::Status::Invalid { .. } => "Invalid".to_string(),
                    };
                    let robust = r.robust.map(|b| if b { "True" } else { "False" }).unwrap_or("");
                    let sp = if r.success_place { "True" } else { "False" };
                    s.push_str(&format!(
                        "{},{},{},{},{},{},{},{},{},{},{}\n",
                        r.line, r.id, r.trial, r.attempt, r.tool, r.x, r.y, sp, robust, ours, d.ours.time_s
                    ));
                }
                write(path, &s)?;
            }
            if *json {
                let levels: BTreeMap<_, _> = rep
                    .levels
                    .iter()
                    .map(|(k, a)| {
                        (k.clone(), serde_json::json!({
                            "total": a.total, "agree": a.agree, "rate": a.rate(),
                            "success_rate": a.success_rate(), "fail_rate": a.fail_rate(), "robust_rate": a.robust_rate(),
                        }))
                    })
                    .collect();
                let o = &rep.overall;
                println!(
                    "{}",
                    serde_json::json!({
                        "total": o.total, "agree": o.agree, "rate": o.rate(), "success_rate": o.success_rate(),
                        "fail_rate": o.fail_rate(), "robust_rate": o.robust_rate(), "levels": levels,
                    })
                );
            }
        }
        Command::Bench { placements, per_level, json } => {
            let path = placements.clone().unwrap_or_else(default_placements);
            let rows = data::read_placements(&path.display().to_string(), &read(&path)?).map_err(|e| e.to_string())?;
            let rows = vtools::bench::first_per_level(&rows, *per_level);
            let start = std::time::Instant::now();
            let now = move || start.elapsed().as_secs_f64() * 1000.0;
            let rep = vtools::bench::bench(&rows, &cfg, &now).map_err(|e| format!("{}: {e}", path.display()))?;
            println!("{:<14} {:>6} {:>10} {:>12} {:>10}", "level", "n", "median ms", "placements/s", "steps");
            for (k, b) in &rep.levels {
                println!(
                    "{:<14} {:>6} {:>10.2} {:>12.1} {:>10.0}",
                    k, b.placements, b.median_ms, b.placements_per_s, b.mean_steps
                );
            }
            println!("{:<14} {:>6} {:>10.2} {:>12.1}", "ALL", rep.placements, rep.median_ms, rep.placements_per_s);
            if *json {
                println!("{}", serde_json::to_string(&rep).map_err(|e| e.to_string())?);
            }
        }
        Command::Grid { level, step, json } => {
            if !(*step > 0.0) {
                return Err(format!("--step must be positive, got {step}"));
            }
            let ids = catalog::resolve(level).map_err(|e| e.to_string())?;
            let start = std::time::Instant::now();
            let mut all = BTreeMap::new();
            for id in ids {
                let lv = catalog::load(id).map_err(|e| e.to_string())?;
                let g = vtools::grid::grid(&lv, *step, &cfg);
                for (tool, t) in &g {
                    println!("{:<14} {:<5} valid {:>6} solved {:>6} p {:.4}", id, tool, t.valid, t.solved, t.p);
                }
                all.insert(id.to_string(), g.into_iter().collect::<BTreeMap<_, _>>());
            }
            eprintln!("grid: {:.1} s", start.elapsed().as_secs_f64());
            if *json {
                println!("{}", serde_json::json!({ "step": step, "levels": all }));
            }
        }
    }
    Ok(())
}
