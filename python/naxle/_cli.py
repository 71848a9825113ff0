"""The ``naxle`` console script of the pip package.

It runs the command line compiled into the extension module (``naxle_cli::main_from_args``, the
code of the cargo-built ``naxle`` binary), so that both behave the same: same output on the
same streams, same exit codes (0 success, 1 a failed run, 2 bad usage or input, 3 an I/O
failure such as a full disk, 130 a run or sweep stopped by Ctrl-C, SIGTERM or SIGHUP).
"""

import signal
import sys
from collections.abc import Callable, Sequence

from . import _naxle


def run(argv: Sequence[str]) -> int:
    """Runs the command line ``argv`` (program name first) and returns its exit code.

    It prints to the process's stdout and stderr (file descriptors 1 and 2, not ``sys.stdout``).
    """
    cli_main: Callable[[list[str]], int] = getattr(_naxle, "_cli_main")
    return cli_main(list(argv))


def main() -> None:
    """Entry point of the ``naxle`` console script: runs ``sys.argv`` and exits with its code."""
    # Ctrl-C as in the binary: the default action (the process ends) everywhere, except during
    # `naxle run` and `naxle sweep`, which install their own handler (stop, finalize the file,
    # exit 130).
    # Python replaced the SIG_DFL it was started with by a handler that would only raise
    # KeyboardInterrupt after the Rust code has returned: put SIG_DFL back. A SIGINT ignored
    # from the start (a background job) stays ignored, as it does for the binary.
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        signal.signal(signal.SIGINT, signal.SIG_DFL)
    sys.exit(run(["naxle", *sys.argv[1:]]))


if __name__ == "__main__":
    main()
