//! Shows what a `step` fuzz input (a corpus file or a crash artifact) is: the model
//! as a demo-set document, then each step's observation and the library's answer.
//!
//!     cargo run --manifest-path fuzz/Cargo.toml --no-default-features --example explain -- FILE

use arbitrary::Arbitrary;
use btr_fuzz::{model_of, observation_of, StepInput, StepSpec};

fn main() {
    let path = std::env::args().nth(1).expect("usage: explain FILE");
    let data = std::fs::read(&path).expect("readable file");
    let input = match StepInput::arbitrary_take_rest(arbitrary::Unstructured::new(&data)) {
        Ok(input) => input,
        Err(e) => return println!("{path}: decodes to no input ({e})"),
    };
    let Some(model) = model_of(&input) else {
        return println!("{path}: the channels or parameters are refused");
    };
    println!("{}", model.to_json_string());
    let Ok(mut replay) = model.replay() else {
        return println!("no demonstrations");
    };
    for spec in input.steps.iter().take(64) {
        match spec {
            StepSpec::Reset => {
                replay.reset();
                println!("reset");
            }
            StepSpec::Step(r) | StepSpec::Staged(r) => {
                let z = observation_of(&model, r);
                match replay.step(&z) {
                    Ok(s) => println!(
                        "{z:?} -> p {:?} p_end {} command {:?}",
                        replay.trajectory_probabilities(),
                        s.p_end,
                        s.command
                    ),
                    Err(e) => println!("{z:?} -> error {:?}: {e}", e.kind()),
                }
            }
        }
    }
}
