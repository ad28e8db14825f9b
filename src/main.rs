//! `vtools`: the native command line. Parses arguments, calls the library, prints.
// Native only. `wasm-pack test` builds every target of the package for wasm32, this one
// included: there it is an empty program.
#![cfg_attr(target_arch = "wasm32", no_main)]
#![cfg(not(target_arch = "wasm32"))]

use clap::{Parser, Subcommand};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use vtools::{catalog, data, simulate, PhysicsConfig};

/// The error `out!` reports when stdout is closed early (`vtools agent Basic | head`): the
/// reader has what it wanted, so `main` exits quietly instead of panicking as `println!` does.
const STDOUT_CLOSED: &str = "stdout closed";

/// `println!` that returns an error from the enclosing function when stdout fails.
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        writeln!(std::io::stdout().lock(), $($arg)*).map_err(|e| {
            if e.kind() == std::io::ErrorKind::BrokenPipe {
                STDOUT_CLOSED.to_string()
            } else {
                format!("writing to stdout: {e}")
            }
        })?
    }};
}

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
    /// List the built-in levels with their group, matched pair and tools; with FILEs, check
    /// those level files (the authors' schema) and list them instead.
    Levels {
        #[arg(long)]
        json: bool,
        /// Level files to check and list (group "file").
        files: Vec<String>,
    },
    /// Place one tool and print the outcome as JSON.
    ///
    /// Prints `{level, tool, x, y, outcome: {status, time_s, steps}, digest}`. `status` is
    /// `solved`, `not_solved` or `invalid` (with the reason the placement was refused);
    /// `time_s` is the level time (s) when the run ended (the goal held, every body at rest,
    /// or the 20 s horizon); `steps` the physics steps computed. `digest` is a SHA-256 (first
    /// 16 bytes, hex) of the recording interval `--every` and the bit patterns of every
    /// dynamic body's pose at each recorded step: the same level, tool, position and physics
    /// give the same digest natively and in wasm, and a different `--every` a different one.
    #[command(verbatim_doc_comment)]
    Run {
        /// A level id (`vtools levels`), or the path of a level file (.json).
        level: String,
        /// The tool's name in the level file: obj1, obj2 or obj3 (`vtools levels` lists each
        /// level's tools).
        tool: String,
        /// Where the tool's origin goes: x in world px from the scene's left edge.
        #[arg(allow_hyphen_values = true)]
        x: f64,
        /// y in world px from the scene's bottom edge (y points up, as in the level files).
        #[arg(allow_hyphen_values = true)]
        y: f64,
        /// Write the trajectory of every dynamic body (JSON) here.
        #[arg(long, value_name = "FILE")]
        trajectory: Option<PathBuf>,
        /// Record every N physics steps (11 = once per 0.1 s tick).
        #[arg(long, default_value_t = 11)]
        every: u32,
        /// Print the solver's contact points (JSON lines) for physics steps FROM..=TO.
        #[arg(long, value_name = "FROM..TO")]
        contacts: Option<String>,
    },
    /// Replay recorded placements and report agreement with their recorded outcome.
    ///
    /// Each row is matched by its Trial to a built-in level (`vtools levels`) or to a level
    /// file given with `--level` (its id is the file name without .json, as the experiment
    /// logs it).
    Replay {
        /// Placements in the human schema (`SuccessPlace` is the recorded outcome).
        #[arg(long, value_name = "CSV", required_unless_present = "runs")]
        placements: Option<PathBuf>,
        /// Model runs in the authors' schema instead (Trial,Idx,AttemptNum,TotalAttempts,...):
        /// the recorded outcome of a placement is a success exactly when it ends a solved run.
        #[arg(long, value_name = "CSV", conflicts_with = "placements")]
        runs: Option<PathBuf>,
        /// A level file (.json, the authors' schema) whose rows to replay too: rows whose
        /// Trial is the file name without .json (`--level study/Mine.json` for Trial `Mine`).
        /// Repeatable; a file named like a built-in level or like another file is an error.
        #[arg(long = "level", value_name = "FILE.json")]
        levels: Vec<String>,
        #[arg(long)]
        json: bool,
        /// Write the placements whose outcome differs (CSV) here.
        #[arg(long, value_name = "FILE")]
        disagreements: Option<PathBuf>,
        /// Leave out rows whose level or tool is unknown (each reported on stderr, counted in
        /// the summary and `--json`) instead of stopping at the first.
        #[arg(long)]
        skip_bad: bool,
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
        /// Write every grid placement (level,tool,x,y,valid,solved) as CSV here.
        #[arg(long, value_name = "FILE")]
        points: Option<PathBuf>,
        /// Correlate the solve fractions with the authors' exhaustive guessing_stats.csv.
        #[arg(long, value_name = "CSV")]
        guessing: Option<PathBuf>,
    },
    /// Compare model runs with human placements (paper's definitions: per-level solve rates and
    /// placements, Pearson r and RMSE with bootstrap 95% intervals) and/or with another model's
    /// runs (`--reference`: the behavioural fingerprint of both files, level by level).
    Compare {
        #[arg(long, value_name = "CSV")]
        model: PathBuf,
        #[arg(long, value_name = "CSV")]
        humans: Option<PathBuf>,
        /// Another run file (e.g. the authors' runs): per level, both files' solve rate,
        /// first-placement solve rate, mean attempts, cumulative curve, exact repeats, whole-number
        /// y, first-placement tools; across levels r, RMSE and mean |diff| of each.
        #[arg(long, value_name = "CSV")]
        reference: Option<PathBuf>,
        /// Write accuracy.svg, attempts.svg and curves.svg here (with --reference also
        /// fingerprint.svg).
        #[arg(long, value_name = "DIR")]
        plot: Option<PathBuf>,
        #[arg(long)]
        json: bool,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Bootstrap resamples (0: no intervals): participants and runs for --humans (and the runs alone
        /// for a second interval of each r), both files' runs for --reference.
        #[arg(long, default_value_t = 1000)]
        bootstrap: usize,
        /// With --humans: a target for the accuracy r; also print the share of the runs-alone
        /// resamples whose r reaches it (how often another file of as many runs would).
        #[arg(long, value_name = "R", value_parser = parse_target_r)]
        reach_accuracy: Option<f64>,
        /// With --humans: the same for the attempts r.
        #[arg(long, value_name = "R", value_parser = parse_target_r)]
        reach_attempts: Option<f64>,
        /// Leave out unreadable rows of the --humans file too (each reported on stderr, with a
        /// count); unreadable rows of model files are always left out and reported.
        #[arg(long)]
        skip_bad: bool,
    },
    /// Run the model once on a level and print each event as one JSON line.
    Agent {
        /// A level id, or the path of a level file (.json).
        level: String,
        /// ssup, no-prior, no-sim, no-update or guessing.
        #[arg(long, default_value = "ssup")]
        model: String,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Agent parameters (JSON, any subset of the fields of AgentConfig).
        #[arg(long, value_name = "FILE")]
        config: Option<PathBuf>,
    },
    /// Run the model many times per level (all cores) and write the runs in the authors'
    /// schema (Trial,Idx,AttemptNum,TotalAttempts,Tool,PosX,PosY).
    Eval {
        #[arg(long, default_value = "ssup")]
        model: String,
        /// original, validation, all, or level ids separated by commas.
        #[arg(long, default_value = "original")]
        levels: String,
        #[arg(long, default_value_t = 250)]
        runs: usize,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        #[arg(long, value_name = "CSV")]
        out: PathBuf,
        /// Only the runs whose global index is i mod n (merge the shards with `vtools merge`).
        #[arg(long, value_name = "i/n")]
        shard: Option<String>,
        #[arg(long, value_name = "FILE")]
        config: Option<PathBuf>,
        /// Add an `Origin` column: where each placement came from (initial sample, policy or
        /// prior proposal, counterfactual).
        #[arg(long)]
        origins: bool,
    },
    /// Join `vtools eval --shard` outputs into the file one unsharded run writes.
    Merge {
        #[arg(required = true, value_name = "CSV")]
        shards: Vec<PathBuf>,
        #[arg(long, value_name = "CSV")]
        out: PathBuf,
        /// Leave out unreadable rows (each reported on stderr, with a count) instead of stopping.
        #[arg(long)]
        skip_bad: bool,
    },
    /// Host a study: serve the pages and store every participant's results in SQLite.
    ///
    /// The experiment page (`/?experiment=1`) sends its results document to this server after
    /// each level and at the end (unless its settings name a `resultsUrl`, or it runs inside
    /// JATOS). `/admin` shows counts; with the environment variable VTOOLS_TOKEN set (16+
    /// characters), `/api/export/placements.csv` (and events.csv, documents.jsonl,
    /// sessions.csv) answer a request with `Authorization: Bearer TOKEN`. Ctrl-C or SIGTERM
    /// stops it.
    #[command(verbatim_doc_comment)]
    Serve {
        /// The built pages (`bash web/build.sh` builds web/).
        #[arg(long, default_value = "web", value_name = "DIR")]
        dir: PathBuf,
        /// The study database (created if missing).
        #[arg(long, default_value = "study.sqlite", value_name = "FILE")]
        db: PathBuf,
        /// Address and port to listen on (port 0: a free one).
        #[arg(long, default_value = "127.0.0.1:8080")]
        addr: String,
        /// Experiment settings served as /experiment.json (default: DIR/experiment.json).
        #[arg(long, value_name = "FILE")]
        config: Option<PathBuf>,
        /// Largest accepted results document, in KiB.
        #[arg(long, default_value_t = 4096, value_name = "KIB")]
        max_body_kib: usize,
        /// Bearer token (16+ characters) for the HTTP export and the status page's session list.
        #[arg(long, env = "VTOOLS_TOKEN", hide_env_values = true, hide = true)]
        token: Option<String>,
    },
    /// Write the data of a `vtools serve` database as files.
    ///
    /// In DIR: placements.csv and events.csv (the page's columns; `vtools replay --placements`
    /// and `vtools compare --humans` read placements.csv as it is), documents.jsonl (each
    /// session's latest document, one per line) and sessions.csv (ids, revision, counts, when
    /// received). Safe while the server runs.
    #[command(verbatim_doc_comment)]
    Export {
        #[arg(long, default_value = "study.sqlite", value_name = "FILE")]
        db: PathBuf,
        /// Write the files here (created if missing).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Only this participant's sessions.
        #[arg(long)]
        participant: Option<String>,
        /// Only this study's sessions (STUDY_ID).
        #[arg(long)]
        study: Option<String>,
        /// Print participants, sessions, completed, partial, placements and events.
        #[arg(long)]
        summary: bool,
        /// Copy the whole database here (SQLite online backup; consistent while the server runs).
        #[arg(long, value_name = "FILE")]
        backup: Option<PathBuf>,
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

/// Levels named by a `--levels`-style argument: a group (`original`, `validation`, `all`),
/// comma-separated ids and level files (`.json`, in the authors' schema) in any mix;
/// built-in levels come in catalog order, then the files in the order given.
fn load_levels(spec: &str) -> Result<Vec<vtools::Level>, String> {
    let (files, ids): (Vec<&str>, Vec<&str>) =
        spec.split(',').map(str::trim).filter(|s| !s.is_empty()).partition(|s| s.ends_with(".json"));
    let mut levels = Vec::new();
    if !ids.is_empty() || files.is_empty() {
        let ids = catalog::resolve(&ids.join(",")).map_err(|e| e.to_string())?;
        for id in vtools::agent::eval::catalog_order(&ids) {
            levels.push(catalog::load(&id).map_err(|e| e.to_string())?);
        }
    }
    for f in files {
        let lv = load_level(f)?;
        if levels.iter().any(|l: &vtools::Level| l.id == lv.id) {
            return Err(format!("{f}: level id '{}' is given twice", lv.id));
        }
        levels.push(lv);
    }
    Ok(levels)
}

/// A level file in the authors' schema (its bytes: text that is not UTF-8 is named as such).
fn read_level_file(path: &str) -> Result<vtools::Level, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read {path}: {e}"))?;
    vtools::Level::from_bytes(path, &bytes).map_err(|e| e.to_string())
}

/// A built-in level id, or the path of a level file in the authors' schema.
fn load_level(arg: &str) -> Result<vtools::Level, String> {
    if arg.ends_with(".json") {
        read_level_file(arg)
    } else {
        catalog::load(arg).map_err(|e| e.to_string())
    }
}

fn physics(cli: &Cli) -> Result<PhysicsConfig, String> {
    match &cli.physics {
        None => Ok(PhysicsConfig::default()),
        Some(p) => PhysicsConfig::from_json(&read(p)?).map_err(|e| format!("{}: {e}", p.display())),
    }
}

fn pct(x: Option<f64>) -> String {
    x.map(|v| format!("{:5.1}%", 100.0 * v)).unwrap_or_else(|| "    -".into())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(&cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if e == STDOUT_CLOSED => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("vtools: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run(cli: &Cli) -> Result<(), String> {
    let cfg = physics(cli)?;
    match &cli.command {
        Command::Levels { json, files } => {
            // (id, group, pair, tools)
            let mut rows: Vec<(String, String, Option<&str>, Vec<(String, String)>)> = Vec::new();
            let describe = |level: &vtools::Level| level.tools.iter().map(|t| (t.name.clone(), t.describe())).collect();
            if files.is_empty() {
                for e in catalog::ENTRIES {
                    let level = catalog::load(e.id).map_err(|err| err.to_string())?;
                    rows.push((e.id.to_string(), e.group.as_str().to_string(), e.pair, describe(&level)));
                }
            }
            for f in files {
                let level = read_level_file(f)?;
                rows.push((level.id.clone(), "file".to_string(), None, describe(&level)));
            }
            if *json {
                let docs: Vec<_> = rows
                    .iter()
                    .map(|(id, group, pair, tools)| {
                        let tools: Vec<_> =
                            tools.iter().map(|(n, d)| serde_json::json!({"name": n, "shape": d})).collect();
                        serde_json::json!({"id": id, "group": group, "pair": pair, "tools": tools})
                    })
                    .collect();
                out!("{}", serde_json::Value::Array(docs));
            } else {
                out!("{:<14} {:<11} {:<11} tools", "level", "group", "pair");
                for (id, group, pair, tools) in &rows {
                    let tools: Vec<_> = tools.iter().map(|(n, d)| format!("{n}: {d}")).collect();
                    out!("{:<14} {:<11} {:<11} {}", id, group, pair.unwrap_or("-"), tools.join(", "));
                }
            }
        }
        Command::Run { level, tool, x, y, trajectory, every, contacts } => {
            let lv = load_level(level)?;
            if lv.tool(tool).is_none() {
                return Err(format!("unknown tool '{tool}' (level {level} has {})", lv.tool_names().join(", ")));
            }
            let action = simulate::Action::new(tool.clone(), *x, *y);
            if let Some(range) = contacts {
                let (from, to) = range
                    .split_once("..")
                    .and_then(|(a, b)| Some((a.parse::<u32>().ok()?, b.parse::<u32>().ok()?)))
                    .ok_or_else(|| format!("--contacts takes FROM..TO (steps), got '{range}'"))?;
                let checker = vtools::PlacementChecker::new(&lv);
                let mut sim = simulate::start(&checker, &lv, Some(&action), &cfg, None).map_err(|e| e.to_string())?;
                let mut step = 0u32;
                let mut lines = Vec::new();
                while !sim.is_finished() && step < to {
                    sim.tick_with(|w| {
                        step += 1;
                        if step >= from && step <= to {
                            lines.push(serde_json::json!({"step": step, "contacts": w.contacts()}));
                        }
                    });
                    for l in lines.drain(..) {
                        out!("{l}");
                    }
                }
            }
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
            out!("{doc}");
        }
        Command::Replay { placements, runs, levels, json, disagreements, skip_bad } => {
            let rows = match (placements, runs) {
                (Some(p), _) => ReplayRows::Placements(data::PlacementReader::open(p).map_err(|e| e.to_string())?),
                (None, Some(r)) => ReplayRows::Runs(data::ModelReader::open(r).map_err(|e| e.to_string())?),
                (None, None) => return Err("replay needs --placements or --runs".to_string()),
            };
            let (rep, unreadable) = replay_cmd(rows, levels, disagreements.as_deref(), *skip_bad, &cfg)?;
            out!(
                "{:<14} {:>6} {:>7} {:>9} {:>9} {:>8} {:>9} {:>8}",
                "level",
                "rows",
                "agree",
                "succ->succ",
                "fail->fail",
                "robust",
                "recorded",
                "here"
            );
            let line = |name: &str, a: &vtools::replay::Agreement| -> Result<(), String> {
                out!(
                    "{:<14} {:>6} {:>7} {:>9} {:>9} {:>8} {:>9} {:>8}",
                    name,
                    a.total,
                    pct(a.rate()),
                    pct(a.success_rate()),
                    pct(a.fail_rate()),
                    pct(a.robust_rate()),
                    pct(a.recorded_solved()),
                    pct(a.ours_solved())
                );
                Ok(())
            };
            for (k, a) in &rep.levels {
                line(k, a)?;
            }
            line("ALL", &rep.overall)?;
            if *json {
                let levels: BTreeMap<_, _> = rep
                    .levels
                    .iter()
                    .map(|(k, a)| {
                        (k.clone(), serde_json::json!({
                            "total": a.total, "agree": a.agree, "rate": a.rate(),
                            "success_rate": a.success_rate(), "fail_rate": a.fail_rate(), "robust_rate": a.robust_rate(),
                            "recorded_solved": a.recorded_solved(), "ours_solved": a.ours_solved(),
                        }))
                    })
                    .collect();
                let o = &rep.overall;
                out!(
                    "{}",
                    serde_json::json!({
                        "total": o.total, "agree": o.agree, "rate": o.rate(), "success_rate": o.success_rate(),
                        "fail_rate": o.fail_rate(), "robust_rate": o.robust_rate(), "levels": levels,
                        "recorded_solved": o.recorded_solved(), "ours_solved": o.ours_solved(),
                        "skipped": rep.skipped_count as u64 + unreadable, "unreadable": unreadable,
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
            out!("{:<14} {:>6} {:>10} {:>12} {:>10}", "level", "n", "median ms", "placements/s", "steps");
            for (k, b) in &rep.levels {
                out!(
                    "{:<14} {:>6} {:>10.2} {:>12.1} {:>10.0}",
                    k,
                    b.placements,
                    b.median_ms,
                    b.placements_per_s,
                    b.mean_steps
                );
            }
            out!("{:<14} {:>6} {:>10.2} {:>12.1}", "ALL", rep.placements, rep.median_ms, rep.placements_per_s);
            if *json {
                out!("{}", serde_json::to_string(&rep).map_err(|e| e.to_string())?);
            }
        }
        Command::Grid { level, step, json, points, guessing } => {
            let levels = load_levels(level)?;
            let start = std::time::Instant::now();
            let mut all = BTreeMap::new();
            let mut csv = String::from("level,tool,x,y,valid,solved\n");
            for lv in &levels {
                let id = lv.id.as_str();
                let pts = vtools::grid::grid_points(&lv, *step, &cfg).map_err(|e| format!("--step: {e}"))?;
                for p in &pts {
                    let (valid, solved) = (p.solved.is_some(), p.solved == Some(true));
                    csv.push_str(&format!("{id},{},{},{},{valid},{solved}\n", p.tool, p.x, p.y));
                }
                let g = vtools::grid::summarize(&lv, &pts);
                for (tool, t) in &g {
                    out!("{:<14} {:<5} valid {:>6} solved {:>6} p {:.4}", id, tool, t.valid, t.solved, t.p);
                }
                all.insert(id.to_string(), g.into_iter().collect::<BTreeMap<_, _>>());
            }
            eprintln!("grid: {:.1} s", start.elapsed().as_secs_f64());
            if let Some(path) = points {
                write(path, &csv)?;
            }
            let fit = match guessing {
                None => None,
                Some(path) => {
                    let theirs = vtools::grid::read_guessing(&path.display().to_string(), &read(path)?)
                        .map_err(|e| e.to_string())?;
                    let ours: Vec<(String, String, f64)> =
                        all.iter().flat_map(|(l, m)| m.iter().map(move |(t, g)| (l.clone(), t.clone(), g.p))).collect();
                    let fit = vtools::grid::fit_guessing(&ours, &theirs);
                    out!(
                        "guessing: {} level-tool pairs, Pearson r {}, levels solvable there but not here: {}",
                        fit.pairs,
                        fit.pearson_r.map_or("-".into(), |r| format!("{r:.3}")),
                        if fit.unsolvable_here.is_empty() { "none".into() } else { fit.unsolvable_here.join(", ") }
                    );
                    Some(fit)
                }
            };
            if *json {
                out!("{}", serde_json::json!({ "step": step, "levels": all, "guessing": fit }));
            }
        }
        Command::Compare {
            model,
            humans,
            reference,
            plot,
            json,
            seed,
            bootstrap,
            reach_accuracy,
            reach_attempts,
            skip_bad,
        } => {
            if humans.is_none() && reference.is_none() {
                return Err("compare: give --humans CSV (human data), --reference CSV (another model's runs) or both"
                    .to_string());
            }
            if humans.is_none() && (reach_accuracy.is_some() || reach_attempts.is_some()) {
                return Err("compare: --reach-accuracy and --reach-attempts need --humans CSV".to_string());
            }
            if let Some(h) = humans {
                let opts = vtools::compare::Options {
                    bootstrap: *bootstrap,
                    seed: *seed,
                    reach: [*reach_accuracy, *reach_attempts],
                };
                compare_cmd(model, h, plot.as_deref(), *json, &opts, *skip_bad)?;
            }
            if let Some(r) = reference {
                compare_models_cmd(model, r, plot.as_deref(), *json, *seed, *bootstrap)?;
            }
        }
        Command::Agent { level, model, seed, config } => {
            use vtools::agent::{Agent, Model};
            let model: Model = model.parse().map_err(|e: vtools::agent::AgentError| e.to_string())?;
            let mut agent = Agent::with_physics(load_level(level)?, model, agent_config(config)?, *seed, cfg)
                .map_err(|e| e.to_string())?;
            loop {
                let e = agent.step();
                out!("{}", serde_json::to_string(&e).map_err(|e| e.to_string())?);
                if e.is_terminal() {
                    break;
                }
            }
        }
        Command::Eval { model, levels, runs, seed, out, shard, config, origins } => {
            eval_cmd(model, levels, *runs, *seed, out, shard.as_deref(), config, *origins, cfg)?;
        }
        Command::Merge { shards, out, skip_bad } => merge_cmd(shards, out, *skip_bad)?,
        Command::Serve { dir, db, addr, config, max_body_kib, token } => {
            let opts = vtools::server::Options {
                dir: dir.clone(),
                db: db.clone(),
                addr: addr.clone(),
                config: config.clone(),
                token: token.clone(),
                max_body: max_body_kib.saturating_mul(1024),
            };
            vtools::server::run(opts).map_err(|e| e.to_string())?;
        }
        Command::Export { db, out, participant, study, summary, backup } => {
            export_cmd(db, out.as_deref(), participant, study, *summary, backup.as_deref())?;
        }
    }
    Ok(())
}

fn export_cmd(
    db: &Path,
    out: Option<&Path>,
    participant: &Option<String>,
    study: &Option<String>,
    summary: bool,
    backup: Option<&Path>,
) -> Result<(), String> {
    use vtools::{export, store};
    if out.is_none() && !summary && backup.is_none() {
        return Err("export: give --out DIR, --summary or --backup FILE".to_string());
    }
    let store = store::Store::open_existing(db).map_err(|e| e.to_string())?;
    let filter = store::Filter { participant: participant.clone(), study: study.clone() };
    if let Some(dir) = out {
        for (file, n) in export::write_dir(&store, &filter, dir).map_err(|e| e.to_string())? {
            eprintln!("export: {} ({n} records)", dir.join(file).display());
        }
    }
    if summary {
        let s = store.summary(&filter).map_err(|e| e.to_string())?;
        out!(
            "participants {}, sessions {}, completed {}, partial {}, placements {}, events {}",
            s.participants,
            s.sessions,
            s.completed,
            s.partial,
            s.placements,
            s.events
        );
    }
    if let Some(path) = backup {
        store.backup(path).map_err(|e| e.to_string())?;
        eprintln!("export: backup of {} in {}", db.display(), path.display());
    }
    Ok(())
}

fn agent_config(path: &Option<PathBuf>) -> Result<vtools::agent::AgentConfig, String> {
    match path {
        None => Ok(vtools::agent::AgentConfig::default()),
        Some(p) => vtools::agent::AgentConfig::from_json(&read(p)?).map_err(|e| format!("{}: {e}", p.display())),
    }
}

#[allow(clippy::too_many_arguments)]
fn eval_cmd(
    model: &str,
    levels: &str,
    runs: usize,
    seed: u64,
    out: &Path,
    shard: Option<&str>,
    config: &Option<PathBuf>,
    origins: bool,
    physics: PhysicsConfig,
) -> Result<(), String> {
    use vtools::agent::eval::{self, EvalSpec, Shard};
    let model = model.parse().map_err(|e: vtools::agent::AgentError| e.to_string())?;
    let shard = shard.map(|s| s.parse::<Shard>()).transpose().map_err(|e| e.to_string())?;
    let cfg = agent_config(config)?;
    let max_attempts = cfg.max_attempts;
    let spec = EvalSpec { levels: load_levels(levels)?, model, cfg, physics, runs, seed, shard };
    let total = eval::jobs(spec.levels.len(), runs, shard).len();
    let bar = indicatif::ProgressBar::new(total as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} runs, {elapsed} elapsed, eta {eta}")
            .map_err(|e| e.to_string())?,
    );
    let start = std::time::Instant::now();
    // indicatif draws nothing when stderr is not a terminal (a batch job's log): there, a
    // line per 5% of the runs instead.
    let plain = !std::io::IsTerminal::is_terminal(&std::io::stderr());
    let done = std::sync::atomic::AtomicUsize::new(0);
    let every = total.div_ceil(20).max(1);
    let tick = || {
        if !plain {
            return bar.inc(1);
        }
        let k = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        if k % every == 0 || k == total {
            let s = start.elapsed().as_secs_f64();
            eprintln!("eval: {k}/{total} runs, {s:.0} s elapsed, eta {:.0} s", s * (total - k) as f64 / k as f64);
        }
    };
    let res = eval::eval(&spec, &tick).map_err(|e| e.to_string())?;
    bar.finish_and_clear();
    let secs = start.elapsed().as_secs_f64();
    write(out, &if origins { res.csv_with_origins(max_attempts) } else { res.csv(max_attempts) })?;
    let n = res.runs.len();
    let solved = res.runs.iter().filter(|r| r.solved).count();
    let physics_runs = res.sims + res.placements;
    let threads = rayon::current_num_threads();
    out!(
        "{n} runs ({solved} solved) on {} level(s), {} simulations + {} placements in {secs:.1} s: \
         {:.0} simulations/s, {:.3} s per run ({:.3} thread-s per run on {threads} threads)",
        spec.levels.len(),
        res.sims,
        res.placements,
        physics_runs as f64 / secs.max(1e-9),
        secs / (n.max(1) as f64),
        secs * threads as f64 / (n.max(1) as f64),
    );
    Ok(())
}

/// Rows replayed per parallel batch (the reader streams; memory holds one batch).
const REPLAY_CHUNK: usize = 4096;

/// The rows `vtools replay` reads, as recorded placements: placements in the human schema,
/// or model runs in the authors' schema (see `vtools::replay::run_placement`).
enum ReplayRows {
    Placements(data::PlacementReader<std::fs::File>),
    Runs(data::ModelReader<std::fs::File>),
}

impl ReplayRows {
    fn skip_bad(self, skip: bool) -> Self {
        match self {
            ReplayRows::Placements(r) => ReplayRows::Placements(r.skip_bad(skip)),
            ReplayRows::Runs(r) => ReplayRows::Runs(r.skip_bad(skip)),
        }
    }

    fn file(&self) -> &str {
        match self {
            ReplayRows::Placements(r) => r.file(),
            ReplayRows::Runs(r) => r.file(),
        }
    }

    fn skipped(&self) -> &data::Skipped {
        match self {
            ReplayRows::Placements(r) => r.skipped(),
            ReplayRows::Runs(r) => r.skipped(),
        }
    }
}

impl Iterator for ReplayRows {
    type Item = Result<data::PlacementRow, data::DataError>;
    fn next(&mut self) -> Option<Self::Item> {
        match self {
            ReplayRows::Placements(r) => r.next(),
            ReplayRows::Runs(rd) => rd.next().map(|r| {
                let r = r?;
                Ok(vtools::replay::run_placement(rd.file(), &r)?)
            }),
        }
    }
}

/// `vtools replay`: reads the placements a batch at a time, replays each batch and writes the
/// disagreements as they come. Returns the report and how many unreadable rows were skipped.
fn replay_cmd(
    rows: ReplayRows,
    level_files: &[String],
    disagreements: Option<&Path>,
    skip_bad: bool,
    cfg: &PhysicsConfig,
) -> Result<(vtools::replay::ReplayReport, u64), String> {
    use std::io::Write;
    use vtools::replay::{BadRows, Replayer};
    let mut rd = rows.skip_bad(skip_bad);
    let name = rd.file().to_string();
    let mut replayer = Replayer::new(cfg, if skip_bad { BadRows::Skip } else { BadRows::Fail });
    for f in level_files {
        if !f.ends_with(".json") {
            return Err(format!("--level {f}: not a level file (.json); built-in levels need no --level"));
        }
        replayer.add_level(load_level(f)?).map_err(|e| format!("{f}: {e}"))?;
    }
    let cannot = |p: &Path, e: std::io::Error| format!("cannot write {}: {e}", p.display());
    let mut out = match disagreements {
        Some(p) => {
            let mut w = std::io::BufWriter::new(std::fs::File::create(p).map_err(|e| cannot(p, e))?);
            w.write_all(b"line,ID,Trial,AttemptNum,Tool,PosX,PosY,SuccessPlace,Robust,Ours,Time\n")
                .map_err(|e| cannot(p, e))?;
            Some((p, w))
        }
        None => None,
    };
    let mut failed: Option<String> = None;
    let mut chunk = Vec::with_capacity(REPLAY_CHUNK);
    loop {
        chunk.clear();
        for r in rd.by_ref().take(REPLAY_CHUNK) {
            chunk.push(r.map_err(|e| e.to_string())?);
        }
        if chunk.is_empty() {
            break;
        }
        replayer
            .push(&chunk, &mut |d| {
                let Some((p, w)) = out.as_mut() else { return };
                let r = &d.row;
                let ours = match &d.ours.status {
                    simulate::Status::Solved => "True",
                    simulate::Status::NotSolved => "False",
                    simulate::Status::Invalid { .. } => "Invalid",
                };
                let robust = r.robust.map(|b| if b { "True" } else { "False" }).unwrap_or("");
                let sp = if r.success_place { "True" } else { "False" };
                let line = format!(
                    "{},{},{},{},{},{},{},{},{},{},{}\n",
                    r.line, r.id, r.trial, r.attempt, r.tool, r.x, r.y, sp, robust, ours, d.ours.time_s
                );
                if let Err(e) = w.write_all(line.as_bytes()) {
                    failed.get_or_insert(cannot(p, e));
                }
            })
            .map_err(|e| format!("{name}: {e}"))?;
        if let Some(e) = failed.take() {
            return Err(e);
        }
    }
    if let Some((p, mut w)) = out {
        w.flush().map_err(|e| cannot(p, e))?;
    }
    let rep = replayer.finish();
    rd.skipped().report("replay", &name);
    for e in &rep.skipped {
        eprintln!("{name}: skipped {e}");
    }
    if rep.skipped_count > rep.skipped.len() {
        eprintln!("{name}: ... and {} more", rep.skipped_count - rep.skipped.len());
    }
    let unreadable = rd.skipped().count;
    let total = rep.skipped_count as u64 + unreadable;
    if total > 0 {
        eprintln!("{name}: {total} row(s) skipped (--skip-bad)");
    }
    Ok((rep, unreadable))
}

/// `vtools merge`: streams the shards (each in the order `vtools eval` writes) into OUT through
/// a temporary file renamed at the end; a shard out of that order is sorted in memory instead.
fn merge_cmd(shards: &[PathBuf], out: &Path, skip_bad: bool) -> Result<(), String> {
    use std::io::Write;
    use vtools::data::{merge_key, merge_model_files, MergeError, MergeInput, ModelReader};
    let key = |id: &str| catalog::ENTRIES.iter().position(|e| e.id == id).unwrap_or(usize::MAX);
    let partial = out.with_file_name(format!(".{}.partial", out.file_name().unwrap_or_default().to_string_lossy()));
    let cannot = |e: std::io::Error| format!("cannot write {}: {e}", partial.display());
    let open = |p: &PathBuf| ModelReader::open(p).map(|r| r.skip_bad(skip_bad)).map_err(|e| e.to_string());
    let run = |inputs: Vec<MergeInput<'_>>| -> Result<u64, MergeError> {
        let mut w = std::io::BufWriter::new(std::fs::File::create(&partial).map_err(|e| MergeError::Write(cannot(e)))?);
        let n = merge_model_files(inputs, &mut w, &key)?;
        w.flush().map_err(|e| MergeError::Write(cannot(e)))?;
        Ok(n)
    };
    let mut readers = shards.iter().map(open).collect::<Result<Vec<_>, String>>()?;
    let inputs: Vec<MergeInput<'_>> =
        readers.iter_mut().map(|r| (r.file().to_string(), Box::new(&mut *r) as Box<dyn Iterator<Item = _>>)).collect();
    let result = match run(inputs) {
        Err(MergeError::Unsorted { file, line }) => {
            eprintln!("merge: {file}: line {line}: rows not in the order `vtools eval` writes; sorting in memory");
            readers = shards.iter().map(open).collect::<Result<Vec<_>, String>>()?;
            let mut sorted = Vec::new();
            for rd in readers.iter_mut() {
                let mut rows = rd.by_ref().collect::<Result<Vec<_>, _>>().map_err(|e| e.to_string())?;
                rows.sort_by_cached_key(|r| merge_key(&key, r));
                sorted.push((rd.file().to_string(), rows));
            }
            run(sorted
                .into_iter()
                .map(|(n, rows)| (n, Box::new(rows.into_iter().map(Ok)) as Box<dyn Iterator<Item = _>>))
                .collect())
        }
        r => r,
    };
    match result {
        Ok(n) => {
            std::fs::rename(&partial, out).map_err(|e| format!("cannot write {}: {e}", out.display()))?;
            for rd in &readers {
                rd.skipped().report("merge", rd.file());
            }
            eprintln!("merge: {n} rows from {} file(s) into {}", shards.len(), out.display());
            Ok(())
        }
        Err(e) => {
            let _ = std::fs::remove_file(&partial);
            Err(e.to_string())
        }
    }
}

fn ci(c: Option<[f64; 2]>) -> String {
    c.map(|[a, b]| format!("[{a:.3}, {b:.3}]")).unwrap_or_default()
}

/// The fingerprint of a run file, read a record at a time (unreadable lines are skipped and
/// reported on stderr); a file whose runs' rows are not together is read whole instead.
fn read_prints(path: &Path) -> Result<BTreeMap<String, vtools::fingerprint::LevelPrint>, String> {
    use vtools::fingerprint::{self, FingerprintError, Fingerprinter};
    let name = path.display().to_string();
    let mut rd = data::ModelReader::open(path).map_err(|e| e.to_string())?.skip_bad(true);
    let mut fp = Fingerprinter::new(&name);
    for r in &mut rd {
        match fp.add(&r.map_err(|e| e.to_string())?) {
            Ok(()) => {}
            Err(e @ FingerprintError::RunSplit { .. }) => {
                eprintln!("compare: {e}; reading {name} whole");
                let (rows, skipped) = data::read_model_rows(&name, &read(path)?, true).map_err(|e| e.to_string())?;
                if !skipped.is_empty() {
                    eprintln!("compare: skipped {} unreadable line(s) of {name}", skipped.len());
                }
                return Ok(fingerprint::fingerprint(&rows));
            }
            Err(e) => return Err(e.to_string()),
        }
    }
    rd.skipped().report("compare", &name);
    Ok(fp.finish())
}

fn compare_models_cmd(
    model: &Path,
    reference: &Path,
    plot: Option<&Path>,
    json: bool,
    seed: u64,
    bootstrap: usize,
) -> Result<(), String> {
    use vtools::fingerprint;
    let mut cmp = fingerprint::compare_prints(read_prints(model)?, read_prints(reference)?);
    if cmp.levels.is_empty() {
        return Err(format!("no level is in both {} and {}", model.display(), reference.display()));
    }
    fingerprint::bootstrap(&mut cmp, bootstrap, seed);
    if !cmp.model_only.is_empty() || !cmp.reference_only.is_empty() {
        eprintln!(
            "compare: levels left out (not in both files): model only {:?}, reference only {:?}",
            cmp.model_only, cmp.reference_only
        );
    }
    out!("model: {}; reference: {} (each cell: model / reference)", model.display(), reference.display());
    out!(
        "{:<14} {:>11} {:>11} {:>11} {:>11} {:>11} {:>11} {:>11}",
        "level",
        "solve",
        "first",
        "attempts",
        "repeat",
        "whole y 1st",
        "same spot 2",
        "first tools"
    );
    let pair = |a: f64, b: f64| format!("{a:.2}/{b:.2}");
    for (k, [m, r]) in &cmp.levels {
        let tools = |p: &fingerprint::LevelPrint| {
            p.first_tools.values().map(|v| format!("{:.0}", 100.0 * v)).collect::<Vec<_>>().join(":")
        };
        out!(
            "{:<14} {:>11} {:>11} {:>11} {:>11} {:>11} {:>11} {:>11}",
            k,
            pair(m.solve, r.solve),
            pair(m.first, r.first),
            format!("{:.2}/{:.2}", m.attempts, r.attempts),
            pair(m.repeat, r.repeat),
            pair(m.whole_y_first, r.whole_y_first),
            pair(m.same_spot_second, r.same_spot_second),
            format!("{}/{}", tools(m), tools(r)),
        );
    }
    out!("{:<17} {:>8} {:>8} {:>8} {:>17}", "across levels", "r", "RMSE", "mean|d|", "means");
    for (name, f) in &cmp.fits {
        let r = f.r.map(|r| format!("{r:.3}")).unwrap_or_else(|| "undefined".into());
        out!(
            "{name:<17} {r:>8} {:>8.3} {:>8.3} {:>17}",
            f.rmse,
            f.mad,
            format!("{:.3} / {:.3}", f.model_mean, f.reference_mean)
        );
    }
    if !cmp.intervals.is_empty() {
        out!("{bootstrap} bootstrap resamples of each file's runs (seed {seed}), 95% intervals:");
        for (name, iv) in &cmp.intervals {
            out!("{name:<17} r {:<16} mean|d| {}", ci(iv.r), ci(iv.mad));
        }
    }
    out!("repeats among all placements: {:.3} / {:.3}", cmp.repeat_pooled[0], cmp.repeat_pooled[1]);
    out!(
        "repeats right after another tool at their spot: {:.3} / {:.3}",
        cmp.repeat_after_spot_pooled[0],
        cmp.repeat_after_spot_pooled[1]
    );
    if let Some(dir) = plot {
        let p = vtools::plots::write_fingerprint(&cmp, dir).map_err(|e| e.to_string())?;
        eprintln!("compare: wrote {}", p.display());
    }
    if json {
        out!("{}", serde_json::to_string(&cmp).map_err(|e| e.to_string())?);
    }
    Ok(())
}

/// A target for a correlation (`--reach-accuracy`, `--reach-attempts`).
fn parse_target_r(s: &str) -> Result<f64, String> {
    let r: f64 = s.trim().parse().map_err(|_| format!("{s:?} is not a number"))?;
    if (-1.0..=1.0).contains(&r) {
        Ok(r)
    } else {
        Err(format!("{r} is not a correlation (from -1 to 1)"))
    }
}

fn compare_cmd(
    model: &Path,
    humans: &Path,
    plot: Option<&Path>,
    json: bool,
    opts: &vtools::compare::Options,
    skip_bad: bool,
) -> Result<(), String> {
    use vtools::compare;
    let (m, h) = (model.display().to_string(), humans.display().to_string());
    let (bootstrap, seed) = (opts.bootstrap, opts.seed);
    let (hr, mr) = (
        data::PlacementReader::open(humans).map_err(|e| e.to_string())?,
        data::ModelReader::open(model).map_err(|e| e.to_string())?,
    );
    let (cmp, h_skipped, m_skipped) = compare::compare_readers(hr, mr, skip_bad, opts).map_err(|e| e.to_string())?;
    h_skipped.report("compare", &h);
    m_skipped.report("compare", &m);
    if !cmp.inconsistent_runs.is_empty() {
        eprintln!(
            "compare: {} run(s) of {m} disagree on TotalAttempts across rows; used each run's first row",
            cmp.inconsistent_runs.len()
        );
    }
    if !cmp.human_only.is_empty() || !cmp.model_only.is_empty() {
        eprintln!(
            "compare: levels left out (not in both files): humans only {:?}, model only {:?}",
            cmp.human_only, cmp.model_only
        );
    }
    out!(
        "{:<14} {:>6} {:>6} {:>8} {:>8} {:>8} {:>8}",
        "level",
        "people",
        "runs",
        "human %",
        "model %",
        "human n",
        "model n"
    );
    for (k, s) in &cmp.levels {
        out!(
            "{:<14} {:>6} {:>6} {:>8} {:>8} {:>8.2} {:>8.2}",
            k,
            s.participants,
            s.runs,
            pct(Some(s.human_accuracy)),
            pct(Some(s.model_accuracy)),
            s.human_attempts,
            s.model_attempts
        );
    }
    let r = |r: Option<f64>| r.map(|r| format!("{r:.3}")).unwrap_or_else(|| "undefined".into());
    out!("{} levels, {bootstrap} bootstrap resamples (seed {seed}), 95% intervals in brackets", cmp.levels.len());
    for ((name, f), target) in [("accuracy", &cmp.accuracy), ("attempts", &cmp.attempts)].into_iter().zip(opts.reach) {
        let reach = match (target, f.r_runs_reach) {
            (Some(t), Some(share)) => format!(", {:.1}% of them >= {t:.3}", 100.0 * share),
            _ => String::new(),
        };
        let runs = f
            .r_ci_runs
            .map(|c| format!("  r with the runs alone resampled {}{reach}", ci(Some(c))))
            .unwrap_or_default();
        out!("{name:<9} r {} {}  RMSE {:.3} {}{runs}", r(f.r), ci(f.r_ci), f.rmse, ci(f.rmse_ci));
    }
    let a = &cmp.mean_attempts;
    out!("mean attempts  human {:.3} {}  model {:.3} {}", a.human, ci(a.human_ci), a.model, ci(a.model_ci));
    if let Some(dir) = plot {
        for p in vtools::plots::write_all(&cmp, dir).map_err(|e| e.to_string())? {
            eprintln!("compare: wrote {}", p.display());
        }
    }
    if json {
        out!("{}", serde_json::to_string(&cmp).map_err(|e| e.to_string())?);
    }
    Ok(())
}
