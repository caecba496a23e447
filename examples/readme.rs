use btr::{Channel, Demonstration, Model, Params};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // one demonstration, 3 s at 10 Hz: drive up to a wall (distance in m) and stop
    let distance: Vec<f64> = (0..30).map(|k| 2.0 - 0.062 * k as f64).collect();
    let speed: Vec<f64> = distance
        .iter()
        .map(|&d| if d > 0.3 { 0.62 } else { 0.0 })
        .collect();
    let mut model = Model::new(
        vec![
            Channel::sensor("distance", 0.0, 2.0, 0.1),
            Channel::motor("speed", 0.0, 1.0),
        ],
        // finished once the replay is in the demonstration's last 3 samples (default 10)
        Params {
            end_steps: 3,
            ..Params::default()
        },
    )?;
    model.add_demo(Demonstration::new(
        distance.iter().map(|&d| vec![d]).collect(), // sensor rows
        speed.iter().map(|&s| vec![s]).collect(),    // motor rows
    ))?;
    // or: let model = Model::from_file("demos.json")?;
    let mut replay = model.replay()?;
    let mut position = 2.0; // the live robot, starting where the demonstration did
    for t in 0..100 {
        let step = replay.step(&[position])?; // NaN = missing reading
        println!(
            "step {t}: distance {position:.2} m, speed {:.2} m/s, p_end {:.3}",
            step.command[0], step.p_end
        );
        if step.finished {
            break;
        }
        position = (position - 0.1 * step.command[0]).max(0.0); // 0.1 s at the command (m/s)
    }
    let p = replay.trajectory_probabilities(); // p(I = i)
    let tau = replay.time_distribution(0)?; // p(τ | I = 0) per sample
    let most_likely = (0..tau.len()).max_by(|&a, &b| tau[a].total_cmp(&tau[b]));
    println!(
        "finished: p(I) = {p:?}, most likely sample {most_likely:?} of {}",
        tau.len()
    );
    Ok(())
}
