//! Writing to stdout without panicking on a closed pipe, and how an error maps to an exit code.

use std::io::{ErrorKind, Write};

/// Writes `text` to stdout. A closed pipe (`naxle presets | head -1`) is reported as an
/// [`std::io::ErrorKind::BrokenPipe`] error, which `main` treats as success.
pub fn print(text: &str) -> anyhow::Result<()> {
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes())?;
    out.flush()?;
    Ok(())
}

/// Whether an error is a broken pipe on stdout: the error of [`print`] itself (an output file
/// on a closed pipe — `naxle sweep -o fifo` — is an I/O failure, not this).
pub fn is_broken_pipe(e: &anyhow::Error) -> bool {
    // The outermost error, not a cause under a context (`downcast_ref` would see through it).
    e.chain()
        .next()
        .and_then(|c| c.downcast_ref::<std::io::Error>())
        .is_some_and(|io| io.kind() == ErrorKind::BrokenPipe)
}

/// The first operating-system error in the chain of `e`: a [`std::io::Error`], or one inside a
/// [`naxle_mcap::McapError`].
pub fn io_error(e: &anyhow::Error) -> Option<&std::io::Error> {
    e.chain().find_map(|c| {
        c.downcast_ref::<std::io::Error>().or_else(|| {
            c.downcast_ref::<naxle_mcap::McapError>()
                .and_then(naxle_mcap::McapError::io_error)
        })
    })
}

/// Whether `e` is an I/O failure (exit 3) rather than bad input (exit 2): it carries an
/// operating-system error that is not about the path or the data given — no space left on the
/// device, a quota, permission denied, a read-only file system, an I/O error of the device.
/// A path that does not exist or is not a file of the right kind (`NotFound`, `NotADirectory`,
/// `IsADirectory`) and a file whose content cannot be read as text or is cut
/// short (`InvalidData`, `UnexpectedEof`) are bad input.
pub fn is_io_failure(e: &anyhow::Error) -> bool {
    io_error(e).is_some_and(|io| {
        !matches!(
            io.kind(),
            ErrorKind::NotFound
                | ErrorKind::NotADirectory
                | ErrorKind::IsADirectory
                | ErrorKind::InvalidInput
                | ErrorKind::InvalidData
                | ErrorKind::UnexpectedEof
                | ErrorKind::AlreadyExists
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use anyhow::Context;

    fn os(code: i32) -> std::io::Error {
        std::io::Error::from_raw_os_error(code)
    }

    #[test]
    fn io_failures_are_told_from_bad_input_through_the_chain() {
        // ENOSPC, EACCES, EROFS, EDQUOT, EIO: the environment failed (3).
        for code in [28, 13, 30, 122, 5] {
            let e = anyhow::Error::new(os(code)).context("cannot write out.csv");
            assert!(is_io_failure(&e), "{code}: {e:#}");
            let mcap = naxle_mcap::McapError::Io {
                path: "x.mcap".into(),
                source: os(code),
            };
            let e = anyhow::Error::new(mcap).context("cannot create x.mcap");
            assert!(is_io_failure(&e), "{code}: {e:#}");
            assert!(!is_broken_pipe(&e));
        }
        // ENOENT, ENOTDIR, EISDIR: the path given is wrong (2).
        for code in [2, 20, 21] {
            let e: anyhow::Result<()> = Err(os(code)).context("cannot read s.toml");
            assert!(!is_io_failure(&e.unwrap_err()), "{code}");
        }
        let e = anyhow::Error::new(std::io::Error::from(ErrorKind::InvalidData));
        assert!(!is_io_failure(&e));
        // No OS error at all: bad input.
        assert!(!is_io_failure(&anyhow::anyhow!("invalid parameter")));
        // A broken pipe is the one of stdout only when it is the error itself.
        let pipe = anyhow::Error::new(std::io::Error::from(ErrorKind::BrokenPipe));
        assert!(is_broken_pipe(&pipe));
        assert!(!is_broken_pipe(&pipe.context("cannot write out.csv")));
    }
}
