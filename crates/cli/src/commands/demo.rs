//! `kinecon demo`: not written yet — running it fails with a clear message.

/// Arguments of `kinecon demo` (none yet).
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Fails: this sub-command is not implemented yet.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`kinecon demo` is not implemented yet")
}
