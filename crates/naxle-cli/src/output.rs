//! Writing to stdout without panicking on a closed pipe.

use std::io::Write;

/// Writes `text` to stdout. A closed pipe (`naxle presets | head -1`) is reported as an
/// [`std::io::ErrorKind::BrokenPipe`] error, which `main` treats as success.
pub fn print(text: &str) -> anyhow::Result<()> {
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes())?;
    out.flush()?;
    Ok(())
}

/// Whether an error is a broken pipe on stdout.
pub fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}
