use anyhow::Result;
use btr_sim::eval;
use btr_sim::tasks::{self, Task};
use clap::Parser;

#[derive(Parser)]
struct Cli {
    #[arg(long, value_enum)]
    task: Task,
    #[arg(long, default_value_t = 40)]
    trials: usize,
    #[arg(long, default_value_t = 2)]
    seed: u64,
    #[arg(long)]
    demos: Option<usize>,
    #[arg(long, default_value_t = 0.3)]
    theta_tau: f64,
}

fn main() -> Result<()> {
    let cli = Cli::parse();
    let t0 = std::time::Instant::now();
    let rec = eval::record(cli.task, 1);
    let rec = match cli.demos { Some(k) => eval::select_even(&rec, k), None => rec };
    let lens: Vec<usize> = rec.iter().map(|r| r.episode.len()).collect();
    eprintln!("recorded {} demos, lengths {}..{}, {:?}", rec.len(), lens.iter().min().unwrap(), lens.iter().max().unwrap(), t0.elapsed());
    let mut p = eval::paper_params();
    p.theta_tau = cli.theta_tau;
    let model = eval::build_model(&rec, &p)?;
    let setups = tasks::test_setups(cli.task, cli.trials);
    let trials = eval::run_trials(&model, &setups, cli.seed, Some("eval"))?;
    if std::env::var("DEBUG_TRIALS").is_ok() {
        for t in &trials {
            let e = t.episode.final_pose();
            eprintln!("{:<12} {:<30} end ({:6.1},{:6.1},{:5.0}°) steps {:4} finished {}", t.outcome.name(), t.setup.label(), e.position.x, e.position.y, e.heading.to_degrees(), t.episode.len(), t.episode.finished);
        }
    }
    let s = eval::Summary::new(cli.task, trials.iter().map(|t| t.outcome));
    print!("{}", s.table());
    let steps: usize = trials.iter().map(|t| t.episode.len()).sum();
    eprintln!("{:?} total, {:.2} ms/step", t0.elapsed(), t0.elapsed().as_secs_f64() * 1000.0 / steps as f64 * 2.0);
    Ok(())
}
