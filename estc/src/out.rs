//! Standard output that a closed pipe does not turn into a panic.
//!
//! `say!` panics when stdout's reader has gone (`estc compare … | head`). Every line
//! `estc` prints goes through `say!` and `put!` instead: a
//! broken pipe ends the process quietly with the status a shell gives a command that
//! SIGPIPE killed (141), as `yes | head` does; any other write error is reported on
//! stderr with status 1. Outputs written to files are complete before anything is printed
//! about them, so stopping here never leaves a half-written file.

use std::fmt::Arguments;
use std::io::{ErrorKind, Write};

/// The status of a command that a broken pipe stopped, 128 + SIGPIPE.
const BROKEN_PIPE_STATUS: i32 = 141;

/// Write `args` to stdout; a failed write ends the process (see the module doc).
pub fn write(args: Arguments<'_>) {
    let mut stdout = std::io::stdout().lock();
    if let Err(e) = stdout.write_fmt(args).and_then(|()| stdout.flush()) {
        if e.kind() == ErrorKind::BrokenPipe {
            std::process::exit(BROKEN_PIPE_STATUS);
        }
        eprintln!("error: cannot write to standard output: {e}");
        std::process::exit(1);
    }
}

/// `say!` that survives a closed pipe.
macro_rules! say {
    () => { $crate::out::write(format_args!("\n")) };
    ($($arg:tt)*) => { $crate::out::write(format_args!("{}\n", format_args!($($arg)*))) };
}

/// `print!` that survives a closed pipe.
macro_rules! put {
    ($($arg:tt)*) => { $crate::out::write(format_args!($($arg)*)) };
}
