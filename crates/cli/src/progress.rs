//! Progress bars of the commands: drawn on stderr only when it is a terminal and the run is
//! not `--quiet` (a pipe or a log file gets none), with the command's template.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;

/// Whether a bar is drawn: stderr is a terminal and the run is not `--quiet`.
pub fn visible(quiet: bool) -> bool {
    !quiet && std::io::stderr().is_terminal()
}

/// A bar of `len` steps with `template` (indicatif's syntax), hidden unless [`visible`].
pub fn bar(len: u64, template: &str, quiet: bool) -> ProgressBar {
    let target = if visible(quiet) {
        ProgressDrawTarget::stderr()
    } else {
        ProgressDrawTarget::hidden()
    };
    let bar = ProgressBar::with_draw_target(Some(len), target);
    if let Ok(style) = ProgressStyle::with_template(template) {
        bar.set_style(style);
    }
    bar
}
