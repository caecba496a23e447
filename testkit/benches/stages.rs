//! Criterion benchmarks of each stage of a step (SPEC §7) and of the whole step, on
//! the paper's 12 and 120 demonstrations × 300 samples × 7 sensors, C_r = 3, θ_τ = 0.3;
//! and of a step with every cell live (demonstrations unlike each other).
//! `cargo bench --bench stages`; `btr-dev bench` measures the larger sets.

use btr::Params;
use btr_testkit::synthetic;
use criterion::{criterion_group, criterion_main, BatchSize, BenchmarkId, Criterion};
use std::hint::black_box;

fn stages(c: &mut Criterion) {
    let mut group = c.benchmark_group("step");
    for demos in [12, 120] {
        let model = synthetic::model(demos, 300, 7, Params::default(), 7).unwrap();
        let observations = synthetic::observations(200, 7, 11);
        // A replay a third into its run (about 15 % of the cells can hold mass there;
        // `btr-dev bench` reports that share over whole replays).
        let mut warm = model.replay().unwrap();
        for obs in &observations[..100] {
            warm.step(obs).unwrap();
        }
        let obs = &observations[100];
        let id = |name: &str| BenchmarkId::new(name, format!("{demos}x300x7"));
        group.bench_function(id("observe"), |b| {
            b.iter_batched_ref(
                || warm.clone(),
                |r| r.observe(black_box(obs)).unwrap(),
                BatchSize::LargeInput,
            )
        });
        group.bench_function(id("end_test+command"), |b| {
            let mut command = [0.0; 2];
            b.iter(|| {
                black_box(warm.end_test());
                warm.command_into(&mut command).unwrap();
                black_box(command)
            })
        });
        group.bench_function(id("predict"), |b| {
            b.iter_batched_ref(|| warm.clone(), |r| r.predict(), BatchSize::LargeInput)
        });
        group.bench_function(id("step"), |b| {
            let mut command = [0.0; 2];
            b.iter_batched_ref(
                || warm.clone(),
                |r| r.step_into(black_box(obs), &mut command).unwrap(),
                BatchSize::LargeInput,
            )
        });
        group.bench_function(id("baseline step"), |b| {
            let baseline = btr_testkit::reference::ReferenceReplay::new(&model).unwrap();
            b.iter_batched_ref(
                || baseline.clone(),
                |r| r.step(black_box(obs)).unwrap(),
                BatchSize::LargeInput,
            )
        });
    }
    group.finish();
    unlike(c);
}

/// A step where every cell is live: 120 demonstrations unlike each other, the run
/// following the first, 200 steps in (every band covers its whole demonstration);
/// and the erf of one recorded sensor's worth of arguments.
fn unlike(c: &mut Criterion) {
    let mut group = c.benchmark_group("unlike");
    let model = synthetic::unlike_model(120, 300, 7, Params::default(), 7).unwrap();
    let observations = synthetic::following_observations(&model, 201, 11);
    let mut warm = model.replay().unwrap();
    for obs in &observations[..200] {
        warm.step(obs).unwrap();
    }
    let obs = &observations[200];
    group.bench_function("step 120x300x7", |b| {
        let mut command = [0.0; 2];
        b.iter_batched_ref(
            || warm.clone(),
            |r| r.step_into(black_box(obs), &mut command).unwrap(),
            BatchSize::LargeInput,
        )
    });
    let arguments: Vec<f64> = (0..4096).map(|i| ((i as f64) * 0.37).sin() * 6.0).collect();
    group.bench_function("erf 4096 lanes", |b| {
        let mut values = arguments.clone();
        b.iter(|| {
            values.copy_from_slice(&arguments);
            btr::special::erf_in_place(black_box(&mut values));
        })
    });
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(std::time::Duration::from_secs(3));
    targets = stages
}
criterion_main!(benches);
