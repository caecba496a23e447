use btr_sim::{eval, episode, tasks::{self, Task}, sensors::SensorNoise, robot::WheelSpeeds, world::Maze};
fn main() {
    let task = Task::Complex;
    let rec = eval::record(task, 1);
    let model = eval::build_model(&rec, &eval::paper_params()).unwrap();
    let k: u64 = std::env::args().nth(1).unwrap().parse().unwrap();
    let setup = tasks::test_setups(task, 24)[k as usize];
    let maze = Maze::new(setup.config);
    let mut rng = eval::stream_rng(5, eval::Stream::Evaluate, k);
    let start = setup.place(&mut rng);
    let mut tr = model.replay().unwrap();
    let mut cmd = vec![0.0; 2];
    let mut log = vec![];
    let e = episode::run(&maze, start, &SensorNoise::default(), 600, &mut rng, |z, pose| {
        let s = tr.step_into(z, &mut cmd).unwrap();
        let p = tr.trajectory_probabilities().to_vec();
        let (mut ex, mut ey, mut eh, mut spread) = (0.0, 0.0, 0.0, 0.0);
        for (i, pi) in p.iter().enumerate() { if *pi < 1e-4 { continue; } let td = tr.time_distribution(i).unwrap(); let mut m=0.0; let mut m2=0.0; for (t, q) in td.iter().enumerate() { let pp = rec[i].episode.trace[t]; ex += pi * q * pp.position.x; ey += pi*q*pp.position.y; eh += pi*q*pp.heading.to_degrees(); m += q * t as f64; m2 += q * (t*t) as f64; } spread += pi * (m2 - m*m).max(0.0).sqrt(); }
        let (bd, bt) = tr.most_likely();
        log.push(format!("robot ({:6.1},{:5.1},{:4.0}) demos ({:6.1},{:5.1},{:4.0}) τ-sd {:4.1} best {bd}@{bt} p {:.2} cmd ({:5.2},{:5.2}) z {:?}", pose.position.x, pose.position.y, pose.heading.to_degrees(), ex, ey, eh, spread, p[bd], cmd[0], cmd[1], z.iter().map(|v| format!("{v:.1}")).collect::<Vec<_>>()));
        if s.finished { episode::Decision::Stop } else { episode::Decision::Drive(WheelSpeeds { left: cmd[0], right: cmd[1] }) }
    });
    println!("trial {k} {} -> {:?}", setup.label(), tasks::classify(&setup, &maze, &e));
    for (t, l) in log.iter().enumerate().step_by(3) { if t < 90 { continue; } if t > 230 { break; } println!("  {t:3} {l}"); }
}
