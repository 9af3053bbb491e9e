"""OpenCL devices, contexts, queues, program cache and host buffers: the one place for them.

Nothing here touches OpenCL at import time. A :class:`Runtime` (context, per-thread queue,
per-thread kernels, programs built once) is created on first use for each device and reused.

Device choice, in order: an explicit ``device=`` argument (a :class:`pyopencl.Device` or a spec
string), the ``HEIGHTNORM_DEVICE`` environment variable, ``PYOPENCL_CTX`` (pyopencl's own grammar),
the first GPU, the PoCL CPU device, any device.

A spec string is one of ``"gpu"``, ``"cpu"``, ``"pocl"``, ``"P"`` or ``"P:D"`` (platform and device
indices, as in ``PYOPENCL_CTX``), or a case-insensitive part of ``"<platform> <device>"``.
"""

from __future__ import annotations

import atexit
import ctypes
import hashlib
import mmap
import os
import re
import sys
import tempfile
import threading
import time
import warnings
import weakref
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
import pyopencl as cl

from ..errors import KernelBuildError, OpenCLUnavailableError
from . import cpu as _cpu
from .constants import program_defines

__all__ = ["DeviceInfo", "Runtime", "get_runtime", "host_empty", "list_devices", "resolve_device"]

_INSTALL_HINT = (
    "no OpenCL platform found; install the PoCL CPU driver with "
    "'pip install \"pyopencl[pocl]\"' (or a GPU vendor's OpenCL driver)"
)


@dataclass(frozen=True)
class DeviceInfo:
    """One OpenCL device as listed by :func:`list_devices`."""

    spec: str  #: "P:D" indices, accepted by ``device=`` and ``--device``
    platform: str
    name: str
    type: str  #: "GPU", "CPU", ...
    version: str
    compute_units: int
    global_mem_mib: int

    def __str__(self) -> str:
        return (f"[{self.spec}] {self.type:<4} {self.name} ({self.platform}; {self.version}; "
                f"{self.compute_units} compute units, {self.global_mem_mib} MiB)")


#: PoCL settings heightnorm changes unless the user has set them, when it creates a
#: :class:`Runtime` (PoCL reads them at each launch). POCL_WORK_GROUP_SPECIALIZATION=0:
#: launches use the one generic work-group function of each kernel instead of compiling another
#: per work-group and grid size. The program binaries this module caches need that generic
#: function anyway (fetching a binary compiles it), so with specialisation a first run compiled
#: each kernel twice: for a colour image's normals 3.5 s for its work-group size and then 4 s
#: for the binary. The kernels run as fast either way (benchmarks/RESULTS.md, round 15).
POCL_DEFAULTS = {"POCL_WORK_GROUP_SPECIALIZATION": "0"}


def _platforms() -> list:
    try:
        platforms = cl.get_platforms()
    except cl.Error as exc:  # CL_PLATFORM_NOT_FOUND_KHR and friends
        raise OpenCLUnavailableError(f"{_INSTALL_HINT} ({exc})") from None
    if not platforms:
        raise OpenCLUnavailableError(_INSTALL_HINT)
    return platforms


def _all_devices() -> list[tuple[int, int, cl.Device]]:
    found = []
    for p_index, platform in enumerate(_platforms()):
        try:
            devices = platform.get_devices()
        except cl.Error:
            continue
        found.extend((p_index, d_index, dev) for d_index, dev in enumerate(devices))
    if not found:
        raise OpenCLUnavailableError(_INSTALL_HINT)
    return found


def _device_type(dev: cl.Device) -> str:
    for flag, name in ((cl.device_type.GPU, "GPU"), (cl.device_type.CPU, "CPU"),
                       (cl.device_type.ACCELERATOR, "ACCELERATOR")):
        if dev.type & flag:
            return name
    return "OTHER"


def list_devices() -> list[DeviceInfo]:
    """List the OpenCL devices this machine offers.

    Returns
    -------
    list of DeviceInfo
        One entry per device; ``str(entry)`` is a readable line and ``entry.spec`` is a string
        accepted by every ``device=`` argument.

    Raises
    ------
    OpenCLUnavailableError
        If there is no OpenCL platform at all (the message says how to install PoCL).

    Examples
    --------
    >>> import heightnorm
    >>> any(d.type in ("CPU", "GPU") for d in heightnorm.list_devices())
    True
    """
    return [
        DeviceInfo(
            spec=f"{p}:{d}",
            platform=dev.platform.name.strip(),
            name=dev.name.strip(),
            type=_device_type(dev),
            version=dev.version.strip(),
            compute_units=int(dev.max_compute_units),
            global_mem_mib=int(dev.global_mem_size) // (1 << 20),
        )
        for p, d, dev in _all_devices()
    ]


def _device_from_spec(spec: str) -> cl.Device:
    text = spec.strip()
    devices = _all_devices()
    low = text.lower()
    if low in ("gpu", "cpu", "accelerator"):
        wanted = {"gpu": cl.device_type.GPU, "cpu": cl.device_type.CPU,
                  "accelerator": cl.device_type.ACCELERATOR}[low]
        for _, _, dev in devices:
            if dev.type & wanted:
                return dev
        raise ValueError(f"device {spec!r}: no {low.upper()} device found "
                         f"(see 'heightnorm devices')")
    match = re.fullmatch(r"(\d+)(?::(\d+))?", text)
    if match:
        p, d = int(match.group(1)), int(match.group(2) or 0)
        for pi, di, dev in devices:
            if (pi, di) == (p, d):
                return dev
        raise ValueError(f"device {spec!r}: no device with platform {p} and index {d} "
                         f"(see 'heightnorm devices')")
    for _, _, dev in devices:
        names = f"{dev.platform.name} {dev.name}".lower()
        if low == "pocl" and "portable computing language" in names:
            return dev
        if low and low in names:
            return dev
    raise ValueError(f"device {spec!r}: matches no OpenCL device; use 'gpu', 'cpu', 'pocl', "
                     f"'P:D' indices or part of a name from 'heightnorm devices'")


def resolve_device(device: cl.Device | str | None = None) -> cl.Device:
    """Pick the OpenCL device for ``device`` (see the module docstring for the order).

    Parameters
    ----------
    device : pyopencl.Device or str or None
        An explicit device, a spec string, or None for the default choice.

    Returns
    -------
    pyopencl.Device

    Examples
    --------
    >>> from heightnorm.cl.runtime import resolve_device
    >>> resolve_device("cpu").type & 2 != 0  # CL_DEVICE_TYPE_CPU
    True
    """
    if isinstance(device, cl.Device):
        return device
    if device is not None:
        if not isinstance(device, str):
            raise TypeError(f"device must be a pyopencl.Device, a spec string or None, "
                            f"not {type(device).__name__}")
        return _device_from_spec(device)
    env = os.environ.get("HEIGHTNORM_DEVICE", "").strip()
    if env:
        return _device_from_spec(env)
    if os.environ.get("PYOPENCL_CTX", "").strip():
        _platforms()
        return cl.create_some_context(interactive=False).devices[0]
    devices = [dev for _, _, dev in _all_devices()]
    for dev in devices:
        if dev.type & cl.device_type.GPU:
            return dev
    for dev in devices:
        if "portable computing language" in dev.platform.name.lower():
            return dev
    return devices[0]


def kernel_folder():
    """The folder holding the OpenCL sources: ``kernels/`` of a source checkout (editable
    installs), else the ``heightnorm.kernels`` package data of an installed wheel."""
    checkout = Path(__file__).resolve().parents[2] / "kernels"
    if (checkout / "common.h").is_file():
        return checkout
    return resources.files("heightnorm.kernels")


def _kernel_source(name: str) -> str:
    """The text of ``kernels/<name>.cl`` with ``#include "x.h"`` lines replaced by the header.

    Headers are inlined on the host so that no driver include path (or a driver's stale header
    cache) is involved.
    """
    folder = kernel_folder()
    text = folder.joinpath(*f"{name}.cl".split("/")).read_text(encoding="utf-8")

    def include(match: re.Match) -> str:
        return (folder / match.group(1)).read_text(encoding="utf-8")

    return re.sub(r'^\s*#include\s+"([\w.]+)"\s*$', include, text, flags=re.MULTILINE)


def binary_cache_dir() -> str | None:
    """Where built programs are kept between processes, or None for no cache.

    ``$HEIGHTNORM_CACHE_DIR`` (empty or ``off``: none), else ``$XDG_CACHE_HOME/heightnorm`` or
    ``~/.cache/heightnorm``; none either when ``$PYOPENCL_NO_CACHE`` is set.
    """
    if os.environ.get("PYOPENCL_NO_CACHE", "").strip().lower() not in ("", "0", "false", "no"):
        return None
    configured = os.environ.get("HEIGHTNORM_CACHE_DIR")
    if configured is not None:
        return None if configured.strip().lower() in ("", "off", "0", "none") else configured
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "heightnorm")


def debug_builds() -> bool:
    """True when build logs are shown: ``HEIGHTNORM_DEBUG=1`` (the CLI's ``--debug`` sets it)."""
    return os.environ.get("HEIGHTNORM_DEBUG", "").strip().lower() not in ("", "0", "false", "no")


#: Serialises builds that point file descriptor 2 elsewhere (it is one per process).
_capture_lock = threading.Lock()


class _CapturedBuild:
    """Collect what a build prints: the driver's own lines on fd 2 (clang's "N warnings
    generated.", which PoCL writes there itself) and pyopencl's ``CompilerWarning``; ``text``
    holds both afterwards. Nothing reaches the user's terminal."""

    def __enter__(self):
        _capture_lock.acquire()
        self.text = ""
        self._warnings = warnings.catch_warnings(record=True)
        self._caught = self._warnings.__enter__()
        warnings.simplefilter("always", cl.CompilerWarning)
        self._saved = self._tmp = None
        try:
            sys.stderr.flush()
            self._tmp = tempfile.TemporaryFile()
            self._saved = os.dup(2)
            os.dup2(self._tmp.fileno(), 2)
        except (OSError, ValueError, AttributeError):
            self._saved = None
        return self

    def __exit__(self, *exc):
        try:
            if self._saved is not None:
                os.dup2(self._saved, 2)
                os.close(self._saved)
                self._tmp.seek(0)
                self.text = self._tmp.read().decode("utf-8", "replace")
            if self._tmp is not None:
                self._tmp.close()
            self._warnings.__exit__(*exc)
            others = [w for w in self._caught if not issubclass(w.category, cl.CompilerWarning)]
            for w in others:  # not ours to hide
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        finally:
            _capture_lock.release()
        return False


def _program_log(prog: cl.Program) -> str:
    try:
        return "\n".join(str(prog.get_build_info(dev, cl.program_build_info.LOG)).strip()
                         for dev in prog.devices)
    except cl.Error:
        return ""


def _binary_path(context: cl.Context, source: str, options: list[str]) -> Path | None:
    """Where the program binary of ``source`` built with ``options`` is kept (None: no cache).
    Keyed by the source, options, device, driver and pyopencl versions."""
    cache_dir = binary_cache_dir()
    if cache_dir is None:
        return None
    device = context.devices[0]
    key = hashlib.sha256("\0".join([
        source, " ".join(options), device.name, device.version, device.driver_version,
        device.platform.version, cl.VERSION_TEXT]).encode()).hexdigest()[:40]
    return Path(cache_dir) / f"{key}.bin"


def _build(context: cl.Context, source: str, options: list[str]
           ) -> tuple[cl.Program, Path | None]:
    """Build ``source`` for the context's device, through a cache of program binaries.

    Returns the program and, when it was built from source, the path its binary should be
    saved to (by :meth:`Runtime.save_binaries`, once its kernels have run), else None.

    pyopencl leaves its binary cache out for PoCL, whose own cache of source builds still costs
    ~40 ms per program; loading the binary takes ~4 ms, which matters for a command line tool
    that builds a program or two per process. Any trouble with the files falls back to a plain
    build.
    """
    device = context.devices[0]
    path = _binary_path(context, source, options)
    if path is not None:
        try:
            binary = path.read_bytes()
            return cl.Program(context, [device], [binary]).build(options=options), None
        except (OSError, cl.Error, ValueError):
            pass
    return cl.Program(context, source).build(options=options), path


def _save_binary(prog: cl.Program, path: Path) -> None:
    try:
        binary = prog.binaries[0]
        path.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path.parent, delete=False) as tmp:
            tmp.write(binary)
        os.replace(tmp.name, path)
    except (OSError, cl.Error, IndexError):
        pass


class Runtime:
    """Context, per-thread queues and kernels, and the program cache for one device.

    Get one with :func:`get_runtime`; do not construct it per call.
    """

    def __init__(self, device: cl.Device):
        for name, value in POCL_DEFAULTS.items():
            os.environ.setdefault(name, value)
        self.device = device
        self.context = cl.Context([device])
        #: True where device memory is host memory (PoCL CPU): buffers wrap numpy arrays.
        self.zero_copy = bool(device.host_unified_memory)
        #: True for CPU devices (kernel layouts differ between CPUs and GPUs).
        self.cpu = bool(device.type & cl.device_type.CPU)
        self.little_endian = bool(device.endian_little)
        self._programs: dict[tuple, cl.Program] = {}
        #: Compiler output of each program built here ("kernels/<name>.cl (options)" -> text),
        #: never printed unless HEIGHTNORM_DEBUG=1 (see :func:`debug_builds`).
        self.build_logs: dict[str, str] = {}
        self._unsaved: list[tuple[cl.Program, Path]] = []
        self._lock = threading.Lock()
        self._local = threading.local()

    def __repr__(self) -> str:
        return f"<heightnorm.Runtime {self.device.name.strip()!r}>"

    @property
    def queue(self) -> cl.CommandQueue:
        """This thread's in-order command queue (created on first use)."""
        q = getattr(self._local, "queue", None)
        if q is None:
            q = self._local.queue = cl.CommandQueue(
                self.context, properties=cl.command_queue_properties.PROFILING_ENABLE)
        return q

    def program(self, name: str, defines: tuple[str, ...] = ()) -> cl.Program:
        """The built program ``kernels/<name>.cl``, built once per context and ``defines``.

        ``defines`` are preprocessor definitions (``"NAME"`` or ``"NAME=VALUE"``) that choose
        which kernels a program instantiates (a source type, a filter), never runtime values.
        """
        defines = tuple(defines)
        key = (name, defines, self.path_defines())
        with self._lock:
            prog = self._programs.get(key)
            if prog is None:
                source = _kernel_source(name)
                options = [f"-D{d}" for d in program_defines(name) + tuple(defines)
                           + self.path_defines()]
                what = f"kernels/{name}.cl" + (f" ({' '.join(options)})" if options else "")
                start = time.perf_counter()
                with _CapturedBuild() as captured:
                    try:
                        prog, binary_path = _build(self.context, source, options)
                        error = None
                    except cl.Error as exc:
                        prog, binary_path, error = None, None, exc
                log = "\n".join(t for t in (captured.text.strip(),
                                            _program_log(prog) if prog is not None else
                                            str(error)) if t)
                self.build_logs[what] = log
                if debug_builds():
                    print(f"heightnorm: build log of {what} "
                          f"({time.perf_counter() - start:.2f} s):\n{log}", file=sys.stderr)
                if error is not None:
                    raise KernelBuildError(
                        f"OpenCL build of {what} failed on "
                        f"{self.device.name.strip()}:\n{error}", build_log=log) from None
                self._programs[key] = prog
                if binary_path is not None:
                    self._unsaved.append((prog, binary_path))
            return prog

    def save_binaries(self) -> None:
        """Write the binaries of programs built from source in this process to the cache
        (:func:`binary_cache_dir`), so that the next process loads them instead of building.

        Called by :meth:`read_into`, i.e. once a program's kernels have run: PoCL compiles a
        kernel for its work-group size at the first launch and puts that into the binary too,
        so a later process compiles nothing. Fetching a PoCL binary compiles the program's
        kernels that have not run yet (~0.3 s each), so this costs the first run, not the
        second (benchmarks/RESULTS.md, round 8).
        """
        with self._lock:
            unsaved, self._unsaved = self._unsaved, []
            for prog, path in unsaved:
                with _CapturedBuild():
                    _save_binary(prog, path)

    @property
    def cpu_path(self) -> str | None:
        """The CPU kernels' code path ("avx512", "avx2", "generic"; None on GPUs), see
        :mod:`heightnorm.cl.cpu`."""
        return _cpu.kernel_path(self.device) if self.cpu else None

    def path_defines(self) -> tuple[str, ...]:
        """The code-path define every program of this device is built with (CPUs only)."""
        return _cpu.path_defines(self.device)

    def kernel(self, program: str, name: str, defines: tuple[str, ...] = ()) -> cl.Kernel:
        """This thread's :class:`pyopencl.Kernel` ``name`` from ``program`` (not shared)."""
        cache = getattr(self._local, "kernels", None)
        if cache is None:
            cache = self._local.kernels = {}
        key = (program, tuple(defines), self.path_defines(), name)
        kern = cache.get(key)
        if kern is None:
            kern = cache[key] = cl.Kernel(self.program(program, defines), name)
        return kern

    # -- host buffers -----------------------------------------------------------------------

    def input_buffer(self, array: np.ndarray) -> cl.Buffer:
        """A read-only buffer holding ``array`` (wrapping it without a copy where possible)."""
        array = np.ascontiguousarray(array)
        flags = cl.mem_flags.READ_ONLY
        flags |= cl.mem_flags.USE_HOST_PTR if self.zero_copy else cl.mem_flags.COPY_HOST_PTR
        return cl.Buffer(self.context, flags, hostbuf=array)

    def scratch_buffer(self, nbytes: int) -> cl.Buffer:
        """A device-only buffer of ``nbytes`` for intermediate results."""
        return cl.Buffer(self.context, cl.mem_flags.READ_WRITE, size=max(int(nbytes), 1))

    def reusable_buffer(self, tag: str, nbytes: int) -> cl.Buffer:
        """A device-only buffer of at least ``nbytes``, kept for this thread and ``tag``.

        For intermediate results: later calls on this thread get the same buffer back (grown
        when too small), which saves allocating and first touching fresh memory every call.
        Safe because each thread's queue runs its commands in order; the contents are not kept.
        """
        cache = getattr(self._local, "buffers", None)
        if cache is None:
            cache = self._local.buffers = {}
        nbytes = max(int(nbytes), 1)
        buf = cache.get(tag)
        if buf is None or buf.size < nbytes:
            buf = cache[tag] = cl.Buffer(self.context, cl.mem_flags.READ_WRITE, size=nbytes)
        return buf

    def output_buffer(self, array: np.ndarray, *, device_reads: bool = False) -> cl.Buffer:
        """A write buffer for ``array``; read it back with :meth:`read_into`.

        ``device_reads=True`` makes it read-write, for results that later kernels also read.
        """
        access = cl.mem_flags.READ_WRITE if device_reads else cl.mem_flags.WRITE_ONLY
        if self.zero_copy:
            return cl.Buffer(self.context, access | cl.mem_flags.USE_HOST_PTR, hostbuf=array)
        return cl.Buffer(self.context, access, size=max(array.nbytes, 1))

    def read_into(self, array: np.ndarray, buffer: cl.Buffer, wait_for=None) -> None:
        """Make ``array`` hold the contents of ``buffer`` (a map on zero-copy devices)."""
        if self.zero_copy:
            mapped, event = cl.enqueue_map_buffer(
                self.queue, buffer, cl.map_flags.READ, 0, array.shape, array.dtype,
                wait_for=wait_for, is_blocking=True)
            mapped.base.release(self.queue)
        else:
            cl.enqueue_copy(self.queue, array, buffer, wait_for=wait_for, is_blocking=True)
        if self._unsaved:
            self.save_binaries()


class _HostPool:
    """Memory for the large arrays the library returns, recycled once the caller drops them.

    A fresh multi-megabyte numpy array is fresh memory: the kernel zeroes each page when it is
    first written, inside the OpenCL kernels' worker threads. For a 4096^2 normal map that
    costs as much as computing it. Arrays from :func:`host_empty` live in anonymous mappings
    that return here when the last array (or view) using them is gone, so that a later call
    writes to memory that is already mapped. At most ``max_free`` bytes wait here.
    """

    min_bytes = 1 << 20
    max_free = 1 << 30

    def __init__(self):
        self._lock = threading.Lock()
        self._free: list[mmap.mmap] = []

    def empty(self, shape, dtype) -> np.ndarray:
        dtype = np.dtype(dtype)
        nbytes = int(np.prod(shape, dtype=np.int64)) * dtype.itemsize
        if nbytes < self.min_bytes:
            return np.empty(shape, dtype)
        size = -(-nbytes // (2 << 20)) * (2 << 20)  # whole huge pages
        raw = self._take(size)
        if raw is None:
            raw = mmap.mmap(-1, size)
            if hasattr(mmap, "MADV_HUGEPAGE"):
                try:
                    raw.madvise(mmap.MADV_HUGEPAGE)
                except OSError:
                    pass
        exporter = (ctypes.c_uint8 * nbytes).from_buffer(raw)
        weakref.finalize(exporter, self._give_back, raw)
        return np.frombuffer(exporter, dtype).reshape(shape)

    def _take(self, size: int):
        with self._lock:
            for i, raw in enumerate(self._free):
                if len(raw) == size:
                    return self._free.pop(i)
        return None

    def _give_back(self, raw: mmap.mmap) -> None:
        with self._lock:
            self._free.append(raw)
            total = sum(len(r) for r in self._free)
            while total > self.max_free:
                old = self._free.pop(0)
                total -= len(old)
                old.close()

    def clear(self) -> None:
        with self._lock:
            free, self._free = self._free, []
        for raw in free:
            raw.close()


_host_pool = _HostPool()


def host_empty(shape, dtype) -> np.ndarray:
    """An uninitialised C-contiguous array for a result handed to the caller.

    Large arrays come from memory recycled from earlier results that are no longer referenced
    (see :class:`_HostPool`); small ones are plain ``np.empty``. The array owns its memory as
    far as the caller can tell: it stays valid for as long as it or any view of it is alive.

    Examples
    --------
    >>> from heightnorm.cl.runtime import host_empty
    >>> host_empty((2048, 2048, 3), "uint8").shape
    (2048, 2048, 3)
    """
    return _host_pool.empty(shape, dtype)


_runtimes: dict[int, Runtime] = {}
_runtimes_lock = threading.Lock()


def get_runtime(device: cl.Device | str | None = None) -> Runtime:
    """The shared :class:`Runtime` for ``device`` (created on first use).

    Examples
    --------
    >>> from heightnorm.cl.runtime import get_runtime
    >>> rt = get_runtime("cpu")
    >>> rt is get_runtime("cpu")
    True
    """
    dev = resolve_device(device)
    key = dev.int_ptr
    with _runtimes_lock:
        rt = _runtimes.get(key)
        if rt is None:
            if not _runtimes:
                atexit.register(_save_binaries_at_exit)
            rt = _runtimes[key] = Runtime(dev)
        return rt


def _save_binaries_at_exit() -> None:
    """Programs built but never read back from (no :meth:`Runtime.read_into`) still get their
    binaries saved when the interpreter exits normally."""
    for rt in list(_runtimes.values()):
        try:
            rt.save_binaries()
        except Exception:  # noqa: BLE001 - never fail an exit over a cache
            pass
