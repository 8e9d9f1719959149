"""A pseudo-terminal whose slave side a driver opens like a serial device, and the base of
the devices emulated behind one."""

from __future__ import annotations

import contextlib
import os
from pathlib import Path
import threading
import tty
from typing import Self

__all__ = ['PtyDevice', 'PtyLink']


class PtyLink:
    """Master/slave pty pair, optionally exposed under a stable symlink.

    The emulator owns the master fd. It also keeps one slave fd open so that the master
    never sees EIO while no driver has the port open.
    """

    def __init__(self, link: str | Path | None = None) -> None:
        self.link = Path(link) if link else None
        self.master = -1
        self._slave = -1
        self.slave_name = ''
        self.open()

    @property
    def path(self) -> str:
        """Path a driver opens: the symlink if any, else the slave device."""
        return str(self.link) if self.link else self.slave_name

    @property
    def is_open(self) -> bool:
        """True while the pty exists."""
        return self.master >= 0

    def open(self) -> None:
        """Create the pty (and the symlink)."""
        self.master, self._slave = os.openpty()
        tty.setraw(self.master)
        tty.setraw(self._slave)
        self.slave_name = os.ttyname(self._slave)
        if self.link:
            self.link.parent.mkdir(parents=True, exist_ok=True)
            tmp = self.link.with_name(self.link.name + '.tmp')
            with contextlib.suppress(FileNotFoundError):
                tmp.unlink()
            os.symlink(self.slave_name, tmp)
            os.replace(tmp, self.link)

    def close(self) -> None:
        """Destroy the pty (a driver holding it sees the port vanish) and the symlink."""
        if self.link:
            with contextlib.suppress(FileNotFoundError):
                self.link.unlink()
        for fd in (self.master, self._slave):
            if fd >= 0:
                with contextlib.suppress(OSError):
                    os.close(fd)
        self.master = self._slave = -1


class PtyDevice:
    """A device emulated behind a :class:`PtyLink`, served by :meth:`run` in a thread.

    Subclasses implement :meth:`run`, which returns once ``self._stop`` is set.

    Args:
        link: optional stable symlink to the pty slave.
    """

    #: Name of the serving thread.
    thread_name = 'pty-device'

    def __init__(self, link: str | Path | None = None) -> None:
        self.pty = PtyLink(link)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    @property
    def path(self) -> str:
        """Device path a driver opens."""
        return self.pty.path

    def run(self) -> None:
        """Serve the device until :meth:`stop` (in the calling thread)."""
        raise NotImplementedError

    def start(self) -> Self:
        """Serve in a background thread."""
        self._thread = threading.Thread(target=self.run, name=self.thread_name, daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        """Stop serving and remove the pty."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        self.pty.close()
