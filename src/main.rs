//! `adpsim`: the command line, a thin layer over the library's `app` module.

use std::process::ExitCode;

fn main() -> ExitCode {
    // Piped into `head`: end quietly like other command-line tools instead
    // of panicking on a closed stdout.
    #[cfg(unix)]
    // SAFETY: restoring the default action of a signal before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    adpsim::app::main()
}
