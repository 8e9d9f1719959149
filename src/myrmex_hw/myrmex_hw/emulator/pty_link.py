"""A pseudo-terminal whose slave side a driver opens like a serial device."""

from __future__ import annotations

import contextlib
import os
from pathlib import Path
import tty

__all__ = ['PtyLink']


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
