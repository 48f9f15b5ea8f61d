//! `kinecon inspect`: not written yet — running it fails with a clear message.

/// Arguments of `kinecon inspect` (none yet).
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Fails: this sub-command is not implemented yet.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`kinecon inspect` is not implemented yet")
}
