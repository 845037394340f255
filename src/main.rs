//! `adpsim`: the command line, a thin layer over the library's `app` module.

use std::process::ExitCode;

fn main() -> ExitCode {
    // Before any thread starts: Mesa's Vulkan layer probes Wayland, which
    // complains on stderr when XDG_RUNTIME_DIR is unset.
    adpsim::render::use_private_runtime_dir();
    // Piped into `head`: end quietly like other command-line tools instead
    // of panicking on a closed stdout.
    #[cfg(unix)]
    // SAFETY: restoring the default action of a signal before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    adpsim::app::main()
}
