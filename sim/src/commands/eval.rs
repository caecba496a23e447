//! `btr-sim eval`: replay a task N times and print the outcome table and the
//! analyses (memory of the poster, facing the poster, entering the corridor,
//! effective demonstrations, collisions by place), or all of it as JSON.

use super::args::{check_picture_path, run_trials, ModelArgs, TrialArgs};
use super::traces::traces_title;
use anyhow::Result;
use btr::Model;
use btr_sim::analysis::collisions;
use btr_sim::analysis::concentration::Concentration;
use btr_sim::analysis::corridor::CorridorEntry;
use btr_sim::analysis::facing::LookPose;
use btr_sim::analysis::memory::MemoryTable;
use btr_sim::analysis::summary::Summary;
use btr_sim::plots;
use btr_sim::run::trial::Trial;
use clap::Args;
use std::path::PathBuf;

#[derive(Args)]
pub struct EvalArgs {
    #[command(flatten)]
    model: ModelArgs,
    #[command(flatten)]
    trials: TrialArgs,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    json: bool,
    /// Also draw the traces to this PNG or SVG file.
    #[arg(long)]
    traces: Option<PathBuf>,
}

pub fn run(args: EvalArgs) -> Result<()> {
    let EvalArgs {
        model: m,
        trials: t,
        json,
        traces,
    } = args;
    if let Some(path) = &traces {
        check_picture_path(path)?;
    }
    let task = m.task()?;
    let model = m.model()?;
    let trials = run_trials(&model, task, &t)?;
    let summary = Summary::new(task, trials.iter().map(|x| x.outcome));
    let memory = MemoryTable::of(task, &trials);
    let concentration = Concentration::of(task, &trials);
    if json {
        let mut v = json_summary(&summary, &trials, &model, &t, &m);
        if let Some(memory) = &memory {
            v["memory"] = serde_json::to_value(memory).expect("counts serialise");
        }
        if let Some(l) = LookPose::of(task, &trials) {
            v["facing_the_poster"] = serde_json::to_value(l).expect("numbers serialise");
        }
        if let Some(e) = CorridorEntry::of(task, &trials) {
            v["entering_right_corridor"] = serde_json::to_value(e).expect("numbers serialise");
        }
        if let Some(c) = &concentration {
            v["effective_demos"] = serde_json::to_value(c).expect("numbers serialise");
        }
        if let Some((along, heading)) = t.start_spread {
            v["start_spread"] = serde_json::json!({"along_cm": along, "heading_deg": heading});
        }
        v["trial_outcomes"] = trials.iter().map(|x| x.outcome.name()).collect();
        v["first_contact"] = counts_object(
            collisions::first_contacts(&trials)
                .iter()
                .map(|(p, n)| (p.name(), *n)),
        );
        v["collision_ends"] = counts_object(
            collisions::collision_ends(task, &trials)
                .iter()
                .map(|(o, n)| (o.name(), *n)),
        );
        println!("{v}");
    } else {
        print!("{}", summary.table());
        if let Some(memory) = &memory {
            print!("{}", memory.table());
        }
        if let Some(l) = LookPose::of(task, &trials) {
            print!("{}", l.line());
        }
        if let Some(e) = CorridorEntry::of(task, &trials) {
            print!("{}", e.line());
        }
        if let Some(c) = &concentration {
            print!("{}", c.line());
        }
        print!("{}", collisions::first_contacts_line(&trials));
        print!("{}", collisions::collision_ends_line(task, &trials));
    }
    if let Some(path) = traces {
        plots::traces(&path, task, &trials, &traces_title(task, &model, t.trials))?;
    }
    Ok(())
}

/// The `--json` object: outcomes overall and per test condition, and the run.
fn json_summary(
    s: &Summary,
    trials: &[Trial],
    model: &Model,
    t: &TrialArgs,
    m: &ModelArgs,
) -> serde_json::Value {
    let p = model.params();
    // outcome counts per test condition (Fig. 12)
    let mut labels: Vec<String> = vec![];
    for x in trials {
        if !labels.contains(&x.setup.label()) {
            labels.push(x.setup.label());
        }
    }
    let by_condition: serde_json::Map<String, serde_json::Value> = labels
        .iter()
        .map(|l| {
            let outcomes = trials
                .iter()
                .filter(|x| &x.setup.label() == l)
                .map(|x| x.outcome);
            (
                l.clone(),
                serde_json::to_value(Summary::new(s.task, outcomes).counts)
                    .expect("counts serialise"),
            )
        })
        .collect();
    serde_json::json!({
        "by_condition": by_condition,
        "task": s.task,
        "trials": s.trials,
        "outcomes": s.outcomes,
        "counts": s.counts,
        "demos": model.demo_count(),
        "seed": t.seed,
        "record_seed": m.record_seed,
        "params": {"theta_tau": p.theta_tau, "theta_i": p.theta_i, "alpha": p.alpha, "command_mode": p.command_mode.name()},
    })
}

/// Named counts as a JSON object.
fn counts_object<'a>(counts: impl Iterator<Item = (&'a str, usize)>) -> serde_json::Value {
    counts
        .map(|(name, n)| (name.to_string(), n.into()))
        .collect::<serde_json::Map<_, _>>()
        .into()
}
