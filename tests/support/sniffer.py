"""Count RTPS (DDS) packets on the machine's non-loopback interfaces with a raw socket.

Needs CAP_NET_RAW (root), which the development machines and CI have. Every Ethernet frame
on each interface is read; an IPv4 or IPv6 UDP datagram whose payload starts with the RTPS
magic ``RTPS`` is a DDS packet.
"""

from __future__ import annotations

import contextlib
import os
import select
import socket
import struct
import threading

ETH_P_ALL = 0x0003
ETH_P_IP = 0x0800
ETH_P_IPV6 = 0x86DD
UDP = 17


def external_interfaces() -> list[str]:
    """Names of the up, non-loopback network interfaces."""
    names = []
    for name in sorted(os.listdir('/sys/class/net')):
        if name == 'lo':
            continue
        with contextlib.suppress(OSError), open(f'/sys/class/net/{name}/operstate') as f:
            if f.read().strip() in ('up', 'unknown'):
                names.append(name)
    return names


def is_rtps_frame(frame: bytes) -> bool:
    """Whether an Ethernet frame carries an RTPS message over UDP."""
    if len(frame) < 14:
        return False
    (ethertype,) = struct.unpack_from('!H', frame, 12)
    offset = 14
    if ethertype == 0x8100 and len(frame) >= 18:
        (ethertype,) = struct.unpack_from('!H', frame, 16)
        offset = 18
    if ethertype == ETH_P_IP and len(frame) >= offset + 20:
        ihl = (frame[offset] & 0x0F) * 4
        if frame[offset + 9] != UDP:
            return False
        payload = offset + ihl + 8
    elif ethertype == ETH_P_IPV6 and len(frame) >= offset + 40:
        if frame[offset + 6] != UDP:
            return False
        payload = offset + 40 + 8
    else:
        return False
    return frame[payload:payload + 4] == b'RTPS'


class RtpsSniffer:
    """Counts RTPS frames seen on the external interfaces while running (a context manager)."""

    def __init__(self, interfaces: list[str] | None = None) -> None:
        self.interfaces = external_interfaces() if interfaces is None else interfaces
        self.frames = 0
        self.rtps = 0
        self._stop = threading.Event()
        self._sockets: list[socket.socket] = []
        self._thread = threading.Thread(target=self._run, daemon=True)

    def __enter__(self) -> RtpsSniffer:
        for name in self.interfaces:
            sock = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.htons(ETH_P_ALL))
            sock.bind((name, 0))
            sock.setblocking(False)
            self._sockets.append(sock)
        self._thread.start()
        return self

    def _run(self) -> None:
        while not self._stop.is_set():
            readable, _, _ = select.select(self._sockets, [], [], 0.1)
            for sock in readable:
                with contextlib.suppress(BlockingIOError):
                    frame = sock.recv(65535)
                    self.frames += 1
                    if is_rtps_frame(frame):
                        self.rtps += 1

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        for sock in self._sockets:
            sock.close()
