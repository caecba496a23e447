//! SPEC §8: results are identical for every value of `threads`, bit for bit — the
//! demonstrations are split into blocks updated in parallel, and every sum over
//! demonstrations is taken in demonstration order.

use btr::{Params, Replay};
use btr_testkit::synthetic;

fn run(threads: usize) -> (Vec<u64>, Vec<u64>) {
    let params = Params {
        threads,
        theta_i: 1e-3,
        ..Params::default()
    };
    let model = synthetic::model(37, 60, 4, params, 3).unwrap();
    let mut replay: Replay = model.replay().unwrap();
    let mut outputs = Vec::new();
    for (t, mut obs) in synthetic::observations(80, 4, 5).into_iter().enumerate() {
        if t % 9 == 0 {
            obs[1] = f64::NAN; // a missing reading now and then
        }
        let step = replay.step(&obs).unwrap();
        outputs.extend(step.command.iter().map(|v| v.to_bits()));
        outputs.push(step.p_end.to_bits());
        outputs.extend(
            replay
                .trajectory_probabilities()
                .iter()
                .map(|v| v.to_bits()),
        );
    }
    let cells = (0..replay.demo_count())
        .flat_map(|i| replay.cells(i).unwrap().to_vec())
        .map(f64::to_bits)
        .collect();
    (outputs, cells)
}

#[test]
fn every_thread_count_gives_the_same_bits() {
    let one = run(1);
    for threads in [2, 3, 8, 0] {
        assert!(
            run(threads) == one,
            "threads = {threads} differs from threads = 1"
        );
    }
}
