"""Keep numba's on-disk cache of a module's kernels fresh when they compile in code of other files.

numba keys a cached kernel on the source of the file that defines it (a hash of that file)
and on the kernel's own bytecode, not on the functions it inlines or calls nor on the
constants it reads from other modules.  ``vehicle.coupling``'s loops inline
``physics.kernel``'s and ``vehicle.kernel``'s functions: after an edit of either alone,
numba would load the old compiled loop.  ``clear_stale`` keeps a stamp (a hash of all
those sources) beside numba's cache files and removes the module's cache entries when the
stamp differs, before the module compiles, so that numba compiles them again.

No numba import at module level: the caller decides whether numba is in use.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

__all__ = ['cache_directory', 'clear_stale', 'snapshot', 'sources_stamp']

#: The stamp's file name in the cache directory: ``<module>`` + this.
STAMP_SUFFIX = '.sources.stamp'


def cache_directory(source_file) -> Path:
    """The directory numba caches the kernels of ``source_file`` in (NUMBA_CACHE_DIR, the
    ``__pycache__`` beside it, or the user-wide cache: numba's own choice of locator)."""
    from numba.core.caching import FunctionCache
    # A stand-in function whose code names the file: numba's locators read only its file
    # and first line, so the directory is the one the module's own kernels are cached in.
    namespace = {}
    exec(compile('def probe():\n    pass\n', os.fspath(source_file), 'exec'), namespace)
    return Path(FunctionCache(namespace['probe']).cache_path)


def sources_stamp(files) -> str:
    """A SHA-256 over the contents of ``files``, in the order given (their names included)."""
    digest = hashlib.sha256()
    for name in files:
        path = Path(name)
        digest.update(path.name.encode() + b'\0')
        digest.update(path.read_bytes())
        digest.update(b'\0')
    return digest.hexdigest()


def snapshot(files) -> str | None:
    """``sources_stamp`` of ``files`` now, or None when one cannot be read: taken when the
    module imports, so that the stamp names the code this process compiles, not what is on
    disk by the time it compiles (an edit or checkout in between)."""
    try:
        return sources_stamp(files)
    except (OSError, ValueError):
        return None


def clear_stale(cached_file, *inlined_from, stamp: str | None = None) -> bool:
    """Remove numba's cache entries of ``cached_file`` when it or a file of ``inlined_from``
    changed since the stamp was written; return True when entries were removed.

    ``stamp``: the sources' ``snapshot`` taken when the module was imported (default: the
    files as they are now).  Only that module's own entries (``<module>.*.nbi`` and ``.nbc``
    in its cache directory) are removed; call it before the module compiles its kernels.
    Without a writable cache directory, or sources it cannot read, it does nothing (numba
    then caches nothing there either, or keys on what it can read).
    """
    cached_file = Path(cached_file)
    module = cached_file.stem
    try:
        if stamp is None:
            stamp = sources_stamp([cached_file, *inlined_from])
        directory = cache_directory(cached_file)
        stamp_file = directory / (module + STAMP_SUFFIX)
        if stamp_file.is_file() and stamp_file.read_text().strip() == stamp:
            return False
        removed = False
        for entry in directory.glob(f'{module}.*'):
            if entry.suffix in ('.nbi', '.nbc'):
                entry.unlink(missing_ok=True)
                removed = True
        # written whole or not at all: a process reading it at the same time sees one stamp
        temporary = directory / f'{module}{STAMP_SUFFIX}.{os.getpid()}.tmp'
        temporary.write_text(stamp + '\n')
        os.replace(temporary, stamp_file)
    except (OSError, RuntimeError, ValueError):
        # no cache directory numba could use (RuntimeError: no locator) or one this process
        # cannot write: numba caches nothing there either; ValueError: a stamp file that is
        # not text
        return False
    return removed
