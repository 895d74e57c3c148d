//! PLACEHOLDER: replaced by the owner of this subcommand.

#[derive(clap::Subcommand)]
pub enum Command {
    /// Build a prior from a floor plan.
    Build {},
}

pub fn run(_cmd: Command) -> anyhow::Result<()> {
    anyhow::bail!("not built yet")
}
