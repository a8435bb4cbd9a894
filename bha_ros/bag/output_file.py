"""The file a bag is written to: append-only, exact about what reached the disk, with room
kept back so a full disk still lets the bag be closed.

The `mcap` writer streams its records into a file object and must never see a write fail
halfway through one (its indexes would then describe bytes that are not there). This file
object therefore takes every write into memory and hands the bytes to the OS in
`flush()` (or once a batch has piled up), with `os.write`, which says exactly how much was
written: bytes the disk refused stay in memory, in order, and nothing is written twice.

A full disk would also leave no room for the MCAP summary and metadata.yaml. On opening,
a reserve file next to the bag takes `reserve_bytes` of the disk; `release_reserve()`
deletes it, which gives that space back for the closing writes.
"""
from __future__ import annotations

import os
from pathlib import Path

# Writes are passed to the OS once this much has piled up in memory, bytes.
_BATCH_BYTES = 256 * 1024


class OutputFile:
    """Append-only binary file for the `mcap` writer (write / tell / flush / close).

    Args:
        path: the file to create; must not exist.
        reserve_path: where to keep the space reserve (created, removed on close).
        reserve_bytes: size of the reserve, bytes (0 = none).

    Raises:
        OSError: the file or the reserve cannot be created (FileExistsError if the file
            exists); a reserve the disk has no room for is an OSError too (ENOSPC).
    """

    def __init__(self, path: Path, reserve_path: Path, reserve_bytes: int) -> None:
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        self._pending = bytearray()
        self._on_disk = 0
        self.error: OSError | None = None  # the last failed write to the OS, if any
        self._reserve: Path | None = None
        if reserve_bytes > 0:
            try:
                self._make_reserve(reserve_path, reserve_bytes)
            except OSError:
                reserve_path.unlink(missing_ok=True)
                os.close(self._fd)
                path.unlink()
                raise
            self._reserve = reserve_path

    @property
    def bytes_on_disk(self) -> int:
        """Bytes the OS has accepted (a prefix of everything written)."""
        return self._on_disk

    def write(self, data: bytes | bytearray | memoryview) -> int:
        """Take `data`; it reaches the OS in order at the next `flush()`. Never raises for
        a disk error (see `error`)."""
        self._pending += data
        if len(self._pending) >= _BATCH_BYTES and self.error is None:
            self._drain()
        return len(data)

    def tell(self) -> int:
        return self._on_disk + len(self._pending)

    def flush(self) -> None:
        """Hand everything pending to the OS.

        Raises:
            OSError: the disk refused some of it (those bytes are kept for a retry).
        """
        self._drain()
        if self.error is not None:
            raise self.error

    def release_reserve(self) -> bool:
        """Delete the space reserve (once). Returns True if there was one."""
        if self._reserve is None:
            return False
        self._drop_reserve(self._reserve)
        self._reserve = None
        return True

    def close(self) -> None:
        """Close the file and drop the reserve; bytes not yet flushed are discarded."""
        self.release_reserve()
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1

    def _drain(self) -> None:
        self.error = None
        while self._pending:
            try:
                done = self._os_write(self._pending)
            except OSError as exc:
                self.error = exc.with_traceback(None)  # a traceback would pin the buffer
                return
            del self._pending[:done]
            self._on_disk += done

    # The three places that touch the disk (a test replaces them to fake a full one).
    def _os_write(self, data: bytearray) -> int:
        return os.write(self._fd, data)

    def _make_reserve(self, path: Path, size: int) -> None:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        try:
            os.posix_fallocate(fd, 0, size)
        finally:
            os.close(fd)

    def _drop_reserve(self, path: Path) -> None:
        path.unlink(missing_ok=True)
