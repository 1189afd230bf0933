//! The `trajopt` tool's bodies: its flags as option structs (`clap::Args` with the `clap`
//! feature, so `tools/trajopt` only maps them to subcommands), their validation into a
//! [`Config`], and the run, `costs` and `measure` subcommands. Messages about skipped tasks
//! go to the `diag` sink the caller passes (the tool's stderr), never straight to stderr.

use std::path::PathBuf;

use super::costs::{self, Ends, Kind, Norm, Term};
use super::model::Model;
use super::reference::{self, Subject};
use super::{Config, Objective, Skip, Solver, TaskReport, Weighting, check_subject, for_each_task};
use super::{non_finite, solve_task, task_data};
use imutraj_core::cli;
use imutraj_core::error::{Error, Result};
use imutraj_core::schema;

/// Refine the ZUPT trajectory of every drinking task (the flags of `trajopt` without a
/// subcommand).
#[derive(Debug, Clone)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct RunOptions {
    /// Input stream with `task`, `phase` and `pos_zupt` (default: standard input).
    pub input: Option<PathBuf>,
    /// Subject file: {"subject", "h1", "h2", "h3", optional "x_drink"} in metres.
    #[cfg_attr(feature = "clap", arg(long, required = true))]
    pub subject: Option<PathBuf>,
    /// Objective: thesis (eqs. 3.2 and 3.5 as printed, the error to the three-level
    /// reference of §3.3.7 and a tie to the ZUPT estimate) or imutraj (the error-model
    /// objective of docs/trajopt.md). The flags below default to the objective's values.
    #[cfg_attr(feature = "clap", arg(long, value_enum, default_value = "thesis"))]
    pub objective: Objective,
    /// Minimiser: exact (a direct solve of a quadratic cost; an interior-point method to a
    /// duality gap of 1e-7 of the cost when it has L1 terms) or lbfgs (argmin, from the ZUPT
    /// estimate).
    #[cfg_attr(feature = "clap", arg(long, value_enum, default_value = "exact"))]
    pub solver: Solver,
    /// End constraint: pinned (starts at the task-frame origin and ends where it started),
    /// closed (ends where it started, start free), free [default: thesis closed, imutraj
    /// pinned].
    #[cfg_attr(feature = "clap", arg(long, value_enum))]
    pub ends: Option<Ends>,
    /// Weighting of the reference and ZUPT-velocity terms along the task: model (error
    /// model: level priors and drift variance; their --w-… are multipliers; imutraj only)
    /// or fixed (each row by its weight) [default: thesis fixed, imutraj model].
    #[cfg_attr(feature = "clap", arg(long, value_enum))]
    pub weighting: Option<WeightingChoice>,
    /// Levels of the reference: three (h1, h2, h3, §3.3.7) or five (also x_drink and
    /// y_bottle of the subject file) [default: thesis three, imutraj five].
    #[cfg_attr(feature = "clap", arg(long, value_enum))]
    pub levels: Option<reference::Levels>,
    /// Error model: σ of a static level of the reference, m.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = Model::default().level_sd))]
    pub level_sd: f64,
    /// Error model: σ of the reference over a dynamic phase, m.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = Model::default().transition_sd))]
    pub transition_sd: f64,
    /// Error model: σ of the velocity of a hand at rest, m/s.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = Model::default().still_sd))]
    pub still_sd: f64,
    /// Error model: precision scale of the ZUPT tie (2 = Brownian-bridge drift).
    #[cfg_attr(feature = "clap", arg(long, default_value_t = Model::default().zupt_gain))]
    pub zupt_gain: f64,
    /// Keep the ZUPT's velocity drift (do not remove it linearly over each interval;
    /// imutraj only: the thesis objective never removes it).
    #[cfg_attr(feature = "clap", arg(long))]
    pub no_dedrift: bool,
    /// Weight of the symmetry (eq. 3.1): thesis, of its mean |s(t) − s(m(t))| (1/m); imutraj, of ∫ per phase, 1/(m²·s) [default: thesis 0, imutraj 0].
    #[cfg_attr(feature = "clap", arg(long))]
    pub w_symmetry: Option<f64>,
    /// Weight of the coupled symmetry (eq. 3.2): thesis 1/m; imutraj over the whole task, 1/(m²·s) [default: thesis 1, imutraj 1000].
    #[cfg_attr(feature = "clap", arg(long))]
    pub w_coupled_symmetry: Option<f64>,
    /// Weight of the jerk (eq. 3.3): thesis s³/m; imutraj s⁵/m² [default: thesis 0, imutraj 0].
    #[cfg_attr(feature = "clap", arg(long))]
    pub w_jerk: Option<f64>,
    /// Weight of the energy: thesis eq. 3.4, mean s², 1/m²; imutraj ∫v², s/m² [default: thesis 0, imutraj 0].
    #[cfg_attr(feature = "clap", arg(long))]
    pub w_energy: Option<f64>,
    /// Weight of the smoothness: thesis eq. 3.5, per-phase mean |ds/dt|, s/m; imutraj ∫a², s³/m² [default: thesis 0.01, imutraj 1e-4].
    #[cfg_attr(feature = "clap", arg(long))]
    pub w_smoothness: Option<f64>,
    /// Weight of the error to the reference: thesis mean |p − p_mj|, 1/m; imutraj ∫(p − p_mj)², 1/(m²·s) [default: thesis 1, imutraj 1].
    #[cfg_attr(feature = "clap", arg(long))]
    pub w_reference: Option<f64>,
    /// Weight of the distance to the ZUPT estimate: thesis mean (p − p_zupt)², 1/m²; imutraj ∫, 1/(m²·s) [default: thesis 200, imutraj 0].
    #[cfg_attr(feature = "clap", arg(long))]
    pub w_zupt: Option<f64>,
    /// Weight of the distance to the ZUPT velocity ∫|d(p − p_zupt)/dt|², s/m² [default: thesis 0, imutraj 1].
    #[cfg_attr(feature = "clap", arg(long))]
    pub w_zupt_velocity: Option<f64>,
    /// Terms to take in L1 (|r|), comma-separated [default: thesis symmetry,
    /// coupled_symmetry, jerk, smoothness (as printed) and reference; imutraj none].
    #[cfg_attr(feature = "clap", arg(long, value_delimiter = ',', value_enum))]
    pub l1: Vec<Kind>,
    /// Terms to take in L2 (r²), comma-separated (overrides the objective's L1 defaults).
    #[cfg_attr(feature = "clap", arg(long, value_delimiter = ',', value_enum))]
    pub l2: Vec<Kind>,
    /// Drift-weighted tie (with --weighting fixed), m: scale the ZUPT terms of an axis by
    /// s²/(s² + e²), e² the mean square of the ZUPT's closure and bottle-return mismatches
    /// there; 0 = off.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 0.0))]
    pub drift_scale: f64,
    /// Field with the estimate to refine, the optimiser's initial estimate and tie (e.g.
    /// `--init pos_rts`, the zupt smoother's trajectory).
    #[cfg_attr(feature = "clap", arg(long, visible_alias = "init", default_value = "pos_zupt"))]
    pub field: String,
    /// L-BFGS: hard cap on iterations per axis.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 20_000))]
    pub max_iters: u64,
    /// Field the optimum is written to.
    #[cfg_attr(feature = "clap", arg(long, default_value = "pos_opt"))]
    pub out_field: String,
    /// Field the reference is written to.
    #[cfg_attr(feature = "clap", arg(long, default_value = "pos_mj"))]
    pub ref_field: String,
    /// Write a per-task JSON report (solve time, costs, skipped tasks) here.
    #[cfg_attr(feature = "clap", arg(long))]
    pub report: Option<PathBuf>,
    /// Largest task, in samples (memory bound).
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 2_000_000))]
    pub max_task_samples: usize,
    /// Solve tasks with samples flagged `sat: true` (sensor at full scale). By default such
    /// a task is skipped and named, like a task with a gap.
    #[cfg_attr(feature = "clap", arg(long))]
    pub allow_saturated: bool,
}

/// `--weighting`: which [`Weighting`] the run gets (the model's σ come from their own flags,
/// which is why this is not [`Weighting`] itself).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum WeightingChoice {
    Model,
    Fixed,
}

/// Every cost functional of two fields per task and axis, as NDJSON.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct CostsOptions {
    /// Input stream (default: standard input).
    pub input: Option<PathBuf>,
    /// First field (e.g. the mocap `ref_task`).
    #[cfg_attr(feature = "clap", arg(long, default_value = "ref_task"))]
    pub a: String,
    /// Second field (e.g. `pos_zupt`).
    #[cfg_attr(feature = "clap", arg(long, default_value = "pos_zupt"))]
    pub b: String,
    /// Subject file: adds the error of each field to the reference.
    #[cfg_attr(feature = "clap", arg(long))]
    pub subject: Option<PathBuf>,
    /// Functionals: thesis (eqs. 3.1–3.5 as printed, each with its own ρ; the reference
    /// error and the distance are mean absolute errors) or imutraj (the time integrals of
    /// the imutraj objective, with --norm).
    #[cfg_attr(feature = "clap", arg(long, value_enum, default_value = "thesis"))]
    pub objective: Objective,
    /// Levels of the reference (with --subject) [default: thesis three, imutraj five].
    #[cfg_attr(feature = "clap", arg(long, value_enum))]
    pub levels: Option<reference::Levels>,
    /// ρ(r) = r² (l2) or |r| (l1) of the imutraj functionals.
    #[cfg_attr(feature = "clap", arg(long, value_enum, default_value = "l2"))]
    pub norm: Norm,
}

/// Per-subject means of the mocap displacement at the phase ends: h1, h2, h3, x_drink.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct MeasureOptions {
    /// Input streams, e.g. every trial of one subject (default: standard input).
    pub inputs: Vec<PathBuf>,
    /// Field to measure.
    #[cfg_attr(feature = "clap", arg(long, default_value = "ref_task"))]
    pub field: String,
}

/// What a run did, per task (also written to `--report`).
#[derive(Debug, Clone)]
pub struct Report {
    pub tasks: Vec<TaskReport>,
}

/// The run's flags checked and turned into a [`Config`]: weights and σ finite and in range,
/// `--drift-scale` only with the fixed weighting.
pub fn config(a: &RunOptions) -> Result<Config> {
    let o = a.objective;
    let w = [
        (Kind::Symmetry, a.w_symmetry),
        (Kind::CoupledSymmetry, a.w_coupled_symmetry),
        (Kind::Jerk, a.w_jerk),
        (Kind::Energy, a.w_energy),
        (Kind::Smoothness, a.w_smoothness),
        (Kind::Reference, a.w_reference),
        (Kind::Zupt, a.w_zupt),
        (Kind::ZuptVelocity, a.w_zupt_velocity),
    ];
    if let Some(k) = a.l1.iter().find(|k| a.l2.contains(k)) {
        return Err(Error::usage(format!("`{}` is in both --l1 and --l2", k.name())));
    }
    let mut terms = Vec::new();
    for (kind, weight) in w {
        let weight = weight.unwrap_or(o.default_weight(kind));
        if !(weight.is_finite() && weight >= 0.0) {
            return Err(Error::usage(format!(
                "--w-{} must be a finite number ≥ 0",
                kind.name().replace('_', "-")
            )));
        }
        let norm = if a.l1.contains(&kind) {
            Norm::L1
        } else if a.l2.contains(&kind) {
            Norm::L2
        } else {
            o.default_norm(kind)
        };
        terms.push(Term { kind, weight, norm });
    }
    let base = match o {
        Objective::Thesis => Config::thesis(),
        Objective::Imutraj => Config::imutraj(),
    };
    let mut cfg = Config {
        terms,
        ends: a.ends.unwrap_or(base.ends),
        levels: a.levels.unwrap_or(base.levels),
        solver: a.solver,
        zupt_field: a.field.clone(),
        max_task_samples: a.max_task_samples,
        allow_saturated: a.allow_saturated,
        ..base
    };
    cfg.lbfgs.max_iters = a.max_iters;
    if !(a.drift_scale.is_finite() && a.drift_scale >= 0.0) {
        return Err(Error::usage("--drift-scale must be a finite number ≥ 0"));
    }
    let weighting = a.weighting.unwrap_or(match o {
        Objective::Thesis => WeightingChoice::Fixed,
        Objective::Imutraj => WeightingChoice::Model,
    });
    if o == Objective::Thesis && weighting == WeightingChoice::Model {
        return Err(Error::usage(
            "--weighting model belongs to --objective imutraj (its error model weighs time integrals, not the thesis's sums)",
        ));
    }
    if a.drift_scale > 0.0 && weighting == WeightingChoice::Model {
        return Err(Error::usage(
            "--drift-scale weights a fixed tie; it needs --weighting fixed (the error model estimates the drift itself)",
        ));
    }
    cfg.drift_scale = (a.drift_scale > 0.0).then_some(a.drift_scale);
    cfg.dedrift = o == Objective::Imutraj && !a.no_dedrift;
    cfg.weighting = match weighting {
        WeightingChoice::Fixed => Weighting::Fixed,
        WeightingChoice::Model => {
            for (name, v) in [
                ("--level-sd", a.level_sd),
                ("--transition-sd", a.transition_sd),
                ("--still-sd", a.still_sd),
                ("--zupt-gain", a.zupt_gain),
            ] {
                if !(v.is_finite() && v > 0.0) {
                    return Err(Error::usage(format!("{name} must be a finite number > 0")));
                }
            }
            Weighting::Model(Model {
                level_sd: a.level_sd,
                transition_sd: a.transition_sd,
                still_sd: a.still_sd,
                zupt_gain: a.zupt_gain,
                ..Model::default()
            })
        }
    };
    Ok(cfg)
}

/// `trajopt` without a subcommand: add `pos_mj` and `pos_opt` to every task sample of the
/// stream, write the `--report` file; skipped tasks are named on `diag`.
pub fn run(opts: &RunOptions, diag: &mut dyn FnMut(&str)) -> Result<Report> {
    let cfg = &config(opts)?;
    let subject_path = opts.subject.as_deref().ok_or_else(|| Error::usage("--subject FILE is required"))?;
    let (input, report) = (opts.input.as_deref(), opts.report.as_deref());
    let subject = Subject::load(subject_path)?;
    if cfg.solver == Solver::Exact
        && (!matches!(cfg.weighting, Weighting::Fixed) || cfg.drift_scale.is_some())
        && cfg.terms.iter().any(|t| t.weight > 0.0 && t.norm == Norm::L1)
    {
        return Err(Error::usage(
            "L1 terms with per-axis weights (--weighting model or --drift-scale) need --solver lbfgs",
        ));
    }
    // Record keys are `&'static str` (the schema's names); two short strings per run.
    let out_field: &'static str = Box::leak(opts.out_field.clone().into_boxed_str());
    let ref_field: &'static str = Box::leak(opts.ref_field.clone().into_boxed_str());
    if out_field == ref_field {
        return Err(Error::usage("--out-field and --ref-field must differ"));
    }
    let mut w = cli::stdout_writer();
    let mut reports: Vec<TaskReport> = Vec::new();
    let w_cell = std::cell::RefCell::new(&mut w);
    for_each_task(
        input,
        cfg.max_task_samples,
        |name, k, recs| {
            for rec in recs.iter() {
                check_subject(name, rec, &subject, subject_path)?;
            }
            let first_line = recs.first().map_or(0, |r| r.line_no);
            let mut rep = TaskReport {
                task: k,
                first_line,
                samples: recs.len(),
                skipped: None,
                solve_ms: None,
                cost_zupt: None,
                cost_opt: None,
                iters: None,
                converged: None,
            };
            let solved = match task_data(name, recs, &cfg.zupt_field, cfg.allow_saturated)? {
                Err(skip) => Err(skip),
                Ok(d) => {
                    let sol = solve_task(&d, &subject, cfg)?;
                    match non_finite(&sol, recs) {
                        Some(skip) => Err(skip),
                        None => Ok(sol),
                    }
                }
            };
            match solved {
                Err(Skip { line, why }) => {
                    diag(&format!("{name}:{line}: task {k} skipped: {why}"));
                    for rec in recs.iter_mut() {
                        rec.set_raw(ref_field, "null");
                        rec.set_raw(out_field, "null");
                    }
                    rep.skipped = Some(why);
                }
                Ok(sol) => {
                    rep.cost_zupt = Some(sol.cost_zupt);
                    rep.cost_opt = Some(sol.cost_opt);
                    rep.solve_ms = Some(sol.ms);
                    rep.iters = sol.iters;
                    rep.converged = sol.converged;
                    if sol.converged == Some(false) {
                        diag(&format!(
                            "{name}:{first_line}: task {k}: the solver stopped at its iteration cap before its tolerance; pos_opt is its last iterate (--report: iters)"
                        ));
                    }
                    let (r, opt) = (&sol.reference, &sol.opt);
                    for (i, rec) in recs.iter_mut().enumerate() {
                        rec.set_f64s(ref_field, &[r[0][i], r[1][i], r[2][i]]);
                        rec.set_f64s(out_field, &[opt[0][i], opt[1][i], opt[2][i]]);
                    }
                }
            }
            reports.push(rep);
            let mut w = w_cell.borrow_mut();
            for rec in recs.iter() {
                w.write(rec)?;
            }
            Ok(())
        },
        |rec| w_cell.borrow_mut().write(&rec),
    )?;
    w.flush()?;
    if let Some(p) = report {
        cli::write_json(
            p,
            &serde_json::json!({
                "objective": cfg.objective,
                "levels": cfg.levels,
                "terms": cfg.terms.iter().filter(|t| t.weight > 0.0).map(|t| serde_json::json!({
                    "term": t.kind, "weight": t.weight, "norm": t.norm
                })).collect::<Vec<_>>(),
                "solver": cfg.solver,
                "ends": cfg.ends,
                "weighting": cfg.weighting,
                "dedrift": cfg.dedrift,
                "tasks": &reports
            }),
        )?;
    }
    Ok(Report { tasks: reports })
}

/// `trajopt costs`: every functional for fields `a` and `b`, per task and axis, as NDJSON;
/// tasks that cannot be scored are named on `diag`.
pub fn costs(opts: &CostsOptions, diag: &mut dyn FnMut(&str)) -> Result<()> {
    let (input, a, b) = (opts.input.as_deref(), opts.a.as_str(), opts.b.as_str());
    let o = opts.objective;
    let levels = opts.levels.unwrap_or(match o {
        Objective::Thesis => reference::Levels::Three,
        Objective::Imutraj => reference::Levels::Five,
    });
    let norm_of = |kind: Kind| match o {
        Objective::Thesis => o.default_norm(kind),
        Objective::Imutraj => opts.norm,
    };
    let subject = opts.subject.as_deref().map(Subject::load).transpose()?.map(|s| s.with_levels(levels));
    let mut w = cli::stdout_writer();
    let w_cell = std::cell::RefCell::new(&mut w);
    for_each_task(
        input,
        Config::default().max_task_samples,
        |name, k, recs| {
            let (da, db) = match (task_data(name, recs, a, true)?, task_data(name, recs, b, true)?) {
                (Ok(x), Ok(y)) => (x, y),
                (Err(Skip { line, why }), _) | (_, Err(Skip { line, why })) => {
                    diag(&format!("{name}:{line}: task {k} skipped: {why}"));
                    return Ok(());
                }
            };
            let n = da.t.len();
            let refp = subject.as_ref().map(|s| reference::reference(&da.t, &da.phases, s));
            let label = |key: &str| {
                recs[0].raw(key).map(|s| serde_json::from_str::<serde_json::Value>(s).unwrap_or_default())
            };
            for axis in 0..3 {
                let mut row = serde_json::Map::new();
                row.insert("task".into(), k.into());
                for key in [schema::SUBJECT, schema::TRIAL] {
                    if let Some(v) = label(key) {
                        row.insert(key.into(), v);
                    }
                }
                row.insert("axis".into(), ["x", "y", "z"][axis].into());
                row.insert("a".into(), a.into());
                row.insert("b".into(), b.into());
                row.insert("objective".into(), serde_json::to_value(o).unwrap_or_default());
                if o == Objective::Imutraj {
                    row.insert("norm".into(), serde_json::to_value(opts.norm).unwrap_or_default());
                }
                let rr: Option<Vec<f64>> = refp.as_ref().map(|r| r.iter().map(|p| p[axis]).collect());
                for kind in costs::ALL {
                    if matches!(kind, Kind::Zupt | Kind::ZuptVelocity)
                        || (kind == Kind::Reference && rr.is_none())
                    {
                        continue;
                    }
                    // Only the reference error is measured against a target.
                    let tgt = if kind == Kind::Reference { rr.as_deref() } else { None };
                    let rows = costs::rows_in(o.form(), kind, n, da.h, &da.phases);
                    let va = costs::value(&rows, norm_of(kind), &da.est[axis], tgt);
                    let vb = costs::value(&rows, norm_of(kind), &db.est[axis], tgt);
                    row.insert(kind.name().into(), serde_json::json!({ "a": va, "b": vb }));
                }
                // Distance between the two fields: the reference error's functional.
                let rows = costs::rows_in(o.form(), Kind::Reference, n, da.h, &da.phases);
                let dist = costs::value(&rows, norm_of(Kind::Reference), &da.est[axis], Some(&db.est[axis]));
                row.insert("distance".into(), dist.into());
                w_cell.borrow_mut().write_value(&row)?;
            }
            Ok(())
        },
        |_| Ok(()),
    )?;
    w.flush()
}

/// `trajopt measure`: h1, h2, h3 and x_drink per subject, as NDJSON.
pub fn measure(opts: &MeasureOptions, diag: &mut dyn FnMut(&str)) -> Result<()> {
    super::measure::measure(&opts.inputs, &opts.field, diag)
}
