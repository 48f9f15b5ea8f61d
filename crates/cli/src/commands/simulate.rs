//! `kinecon simulate`: not written yet — running it fails with a clear message.

/// Arguments of `kinecon simulate` (none yet).
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Fails: this sub-command is not implemented yet.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`kinecon simulate` is not implemented yet")
}
