//! What storing the recorded values as `f32` would cost in exactness: every golden case
//! and generated sets replayed twice, once with the recorded values rounded to `f32`,
//! the worst difference printed as a multiple of the SPEC §12 tolerance
//! (1e-9 + 1e-6·|want|, want = the `f64` replay) over every step's p_trajectory,
//! command and p_end. Above 1 means `f32` storage would not be exact.
//!
//!     cargo run --release -p btr-testkit --example f32_storage_error

use btr::{Case, Model, Params};
use btr_testkit::synthetic;
use std::path::Path;

/// `model` with every recorded sensor value (and motor value if `motors`) rounded to f32.
fn rounded(model: &Model, motors: bool) -> btr::Result<Model> {
    let mut out = Model::new(model.channels().to_vec(), model.params().clone())?;
    let round = |rows: &mut Vec<Vec<f64>>| {
        rows.iter_mut()
            .flatten()
            .for_each(|x| *x = *x as f32 as f64)
    };
    for i in 0..model.demo_count() {
        let mut demo = model
            .demonstration(i)
            .expect("a demonstration of the model");
        round(&mut demo.sensors);
        if motors {
            round(&mut demo.motors);
        }
        out.add_demo(demo)?;
    }
    Ok(out)
}

/// The worst |got − want| / (1e-9 + 1e-6·|want|) of `rounded` against `exact`.
fn worst(rounded: &Model, exact: &Model, observations: &[Vec<f64>]) -> btr::Result<f64> {
    let (mut got, mut want) = (rounded.replay()?, exact.replay()?);
    let ratio = |g: f64, w: f64| (g - w).abs() / (1e-9 + 1e-6 * w.abs());
    let mut worst: f64 = 0.0;
    for observation in observations {
        let (g, w) = (got.step(observation)?, want.step(observation)?);
        worst = worst.max(ratio(g.p_end, w.p_end));
        for (g, w) in g.command.iter().zip(&w.command) {
            worst = worst.max(ratio(*g, *w));
        }
        let (gp, wp) = (
            got.trajectory_probabilities(),
            want.trajectory_probabilities(),
        );
        for (g, w) in gp.iter().zip(wp) {
            worst = worst.max(ratio(*g, *w));
        }
    }
    Ok(worst)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let golden = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/golden");
    let mut paths: Vec<_> = std::fs::read_dir(&golden)?
        .filter_map(|entry| entry.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    paths.sort();
    let (mut sensors, mut both, mut over) = (0.0f64, 0.0f64, 0);
    for path in &paths {
        let case = Case::from_file(path)?;
        let s = worst(
            &rounded(&case.model, false)?,
            &case.model,
            &case.observations,
        )?;
        let b = worst(
            &rounded(&case.model, true)?,
            &case.model,
            &case.observations,
        )?;
        over += usize::from(s > 1.0 || b > 1.0);
        (sensors, both) = (sensors.max(s), both.max(b));
    }
    println!(
        "golden cases: {over} of {} beyond the tolerance; worst {sensors:.2} × the tolerance \
         (sensors in f32), {both:.2} × (sensors and motors)",
        paths.len()
    );
    for seed in 1..=3 {
        let params = Params::default();
        let tracking = synthetic::model(120, 300, 7, params.clone(), seed)?;
        let tracking_run = synthetic::observations(300, 7, seed);
        let unlike = synthetic::unlike_model(120, 300, 7, params, seed)?;
        let unlike_run = synthetic::following_observations(&unlike, 300, seed);
        println!(
            "seed {seed}, 120×300×7: tracking {:.2} ×, unlike {:.2} × the tolerance (sensors in f32)",
            worst(&rounded(&tracking, false)?, &tracking, &tracking_run)?,
            worst(&rounded(&unlike, false)?, &unlike, &unlike_run)?,
        );
    }
    Ok(())
}
