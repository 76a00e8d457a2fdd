//! Runs a scenario file through the `slung` library and prints the summary.

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args().nth(1).unwrap_or_else(|| "scenarios/paper-exp3.toml".into());
    let scenario = slung::Scenario::from_path(&path)?;
    let summary = scenario.simulation().seed(7).run()?;
    print!("{}", summary.table());
    if summary.outcome == slung::Outcome::Delivered { Ok(()) } else { Err(format!("{:?}", summary.outcome).into()) }
}
