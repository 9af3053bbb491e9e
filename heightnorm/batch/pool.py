"""Many conversions at once: a pool of worker threads, failures recorded per file."""

from __future__ import annotations

import os
import threading
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

from ..validate import check_int
from .files import Cancelled, convert_file

__all__ = ["BatchResult", "convert_batch"]


@dataclass
class BatchResult:
    """Outcome of :func:`convert_batch`: lists of (input, output or message)."""

    converted: list[tuple[Path, Path]]
    skipped: list[tuple[Path, str]]
    failed: list[tuple[Path, str]]


def convert_batch(pairs, *, jobs: int | None = None, skip_existing: bool = False,
                  on_done=None, cancel: threading.Event | None = None,
                  errors=(ValueError, TypeError, OSError), **options) -> BatchResult:
    """Convert many (input, output) pairs with ``jobs`` worker threads.

    Reading, computing and writing of different files overlap; each thread has its own OpenCL
    queue and kernels. A file that fails is recorded with its message and the batch goes on.

    Parameters
    ----------
    pairs : iterable of (path, path)
        Inputs and their outputs.
    jobs : int, optional
        Worker threads (default: the number of CPU cores).
    skip_existing : bool
        Skip (rather than fail) pairs whose output exists, unless ``overwrite=True``.
    on_done : callable, optional
        Called in the calling thread as ``on_done(input, status, detail)`` after each file, with
        status "converted", "skipped" or "failed".
    cancel : threading.Event, optional
        Set it to stop: files not started are dropped, running ones stop before writing.
    errors : tuple of exception types
        Exceptions recorded as a failed file; others propagate.
    **options
        Options of :func:`convert_file`.

    Returns
    -------
    BatchResult

    Examples
    --------
    >>> import numpy as np, heightnorm, tempfile, os
    >>> from heightnorm.batch.pool import convert_batch
    >>> d = tempfile.mkdtemp()
    >>> heightnorm.write_image(os.path.join(d, "a.png"), np.zeros((8, 8), np.uint8))
    >>> r = convert_batch([(os.path.join(d, "a.png"), os.path.join(d, "a_n.png")),
    ...                    (os.path.join(d, "missing.png"), os.path.join(d, "m_n.png"))], jobs=2)
    >>> len(r.converted), len(r.failed)
    (1, 1)
    """
    pairs = [(Path(i), Path(o)) for i, o in pairs]
    jobs = jobs or os.cpu_count() or 1
    check_int("jobs", jobs, low=1)
    cancel = cancel or threading.Event()
    result = BatchResult([], [], [])
    overwrite = options.get("overwrite", False)
    todo = []
    for inp, out in pairs:
        if skip_existing and not overwrite and out.exists():
            result.skipped.append((inp, f"{out}: already exists"))
            if on_done:
                on_done(inp, "skipped", f"{out}: already exists")
        else:
            todo.append((inp, out))

    def run(inp, out):
        if cancel.is_set():
            raise Cancelled(f"{inp}: cancelled")
        convert_file(inp, out, cancel=cancel, **options)
        return out

    executor = ThreadPoolExecutor(max_workers=min(jobs, max(1, len(todo))),
                                  thread_name_prefix="heightnorm")
    try:
        futures = {executor.submit(run, inp, out): inp for inp, out in todo}
        for future in as_completed(futures):
            inp = futures[future]
            try:
                out = future.result()
            except Cancelled:
                continue
            except errors as exc:
                result.failed.append((inp, str(exc)))
                if on_done:
                    on_done(inp, "failed", str(exc))
            else:
                result.converted.append((inp, out))
                if on_done:
                    on_done(inp, "converted", str(out))
    except BaseException:
        cancel.set()
        raise
    finally:
        executor.shutdown(wait=True, cancel_futures=True)
    return result
