//! PLACEHOLDER: replaced by the owner of this subcommand.

#[derive(clap::Subcommand)]
pub enum Command {
    /// Write the simulated building's floor plan.
    Building {},
}

pub fn run(_cmd: Command) -> anyhow::Result<()> {
    anyhow::bail!("not built yet")
}
