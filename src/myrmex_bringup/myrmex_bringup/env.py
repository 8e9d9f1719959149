"""The process environment of every Myrmex process: DDS kept local, ROS wheels ready.

Without a ROS installation, rclpy comes from PyPI wheels whose ``.pth`` bootstrapper
re-executes every Python start with their library path set. A child started with that path
already in ``LD_LIBRARY_PATH`` and ``_ROS_WHEELS_BOOTSTRAP_COMPLETE=1`` skips the re-exec,
which halves its start-up time. Fast DDS multicasts on every interface unless discovery is
kept on this machine, so ``ROS_AUTOMATIC_DISCOVERY_RANGE`` defaults to ``LOCALHOST``.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
import contextlib
import fcntl
import os
from pathlib import Path
import sys
import sysconfig
import tempfile

__all__ = [
    'DEFAULT_DOMAIN_ID',
    'DISCOVERY_RANGE',
    'TOOL_DOMAIN_IDS',
    'find_executable',
    'node_env',
    'package_share',
    'reserve_domain',
    'resolve_domain_id',
    'ros_library_path',
]

DISCOVERY_RANGE = 'LOCALHOST'
DEFAULT_DOMAIN_ID = 42
TOOL_DOMAIN_IDS = range(60, 101)


def ros_library_path(prefix: str | None = None) -> list[str]:
    """Library folders the ROS wheels of the interpreter at ``prefix`` need on the loader path."""
    base = Path(prefix or sys.prefix)
    site = Path(sysconfig.get_paths(vars={'base': str(base), 'platbase': str(base)})['purelib'])
    folders = [str(base / 'lib')]
    if site.is_dir():
        folders += sorted(str(p.resolve()) for p in site.glob('ros_*.libs') if p.is_dir())
    return folders


def resolve_domain_id(domain_id: int | None = None,
                      base: Mapping[str, str] | None = None) -> int:
    """``domain_id``, else ``$ROS_DOMAIN_ID`` of ``base`` (default ``os.environ``), else 42."""
    if domain_id is not None:
        return int(domain_id)
    return int((os.environ if base is None else base).get('ROS_DOMAIN_ID')
               or DEFAULT_DOMAIN_ID)


def node_env(
    domain_id: int | None = None,
    base: Mapping[str, str] | None = None,
    extra: Mapping[str, str] | None = None,
) -> dict[str, str]:
    """Environment for a child process that speaks DDS.

    Args:
        domain_id: ``ROS_DOMAIN_ID`` to force; ``None`` keeps the caller's, or
            :data:`DEFAULT_DOMAIN_ID` if it has none.
        base: environment to start from (default ``os.environ``).
        extra: variables set last.

    Returns:
        A new environment with discovery on localhost unless ``base`` sets
        ``ROS_AUTOMATIC_DISCOVERY_RANGE``, the wheels' library path and bootstrap flag, and
        unbuffered Python output so log lines arrive as they are written.
    """
    env = dict(os.environ if base is None else base)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', DISCOVERY_RANGE)
    env['ROS_DOMAIN_ID'] = str(resolve_domain_id(domain_id, env))
    current = [p for p in env.get('LD_LIBRARY_PATH', '').split(os.pathsep) if p]
    wanted = [p for p in ros_library_path() if p not in current]
    env['LD_LIBRARY_PATH'] = os.pathsep.join(wanted + current)
    env['_ROS_WHEELS_BOOTSTRAP_COMPLETE'] = '1'
    env['PYTHONUNBUFFERED'] = '1'
    env.setdefault('RCUTILS_COLORIZED_OUTPUT', '0')
    env.update(extra or {})
    return env


def _prefixes(env: Mapping[str, str] | None = None) -> list[Path]:
    source = os.environ if env is None else env
    prefixes = [Path(p) for p in source.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    workspace = Path(__file__).resolve().parents[4] / 'ros2_ws' / 'install'
    if workspace.is_dir():
        prefixes += sorted(p for p in workspace.iterdir() if p.is_dir())
    return prefixes


def find_executable(package: str, executable: str, env: Mapping[str, str] | None = None) -> Path:
    """Path of an installed executable, found as ``ros2 run`` finds it (``lib/<package>``).

    Raises:
        FileNotFoundError: if no prefix on ``AMENT_PREFIX_PATH`` (or this repository's
            ``ros2_ws/install``) has it; the message says to build the workspace.
    """
    for prefix in _prefixes(env):
        candidate = prefix / 'lib' / package / executable
        if candidate.is_file() and os.access(candidate, os.X_OK):
            return candidate
    msg = (f'executable {executable!r} of package {package!r} not found on AMENT_PREFIX_PATH; '
           "build the workspace ('make build') and run through scripts/rosenv")
    raise FileNotFoundError(msg)


def package_share(package: str, env: Mapping[str, str] | None = None) -> Path:
    """The ``share/<package>`` folder of an installed package.

    Raises:
        FileNotFoundError: if the package is not installed on any prefix.
    """
    for prefix in _prefixes(env):
        candidate = prefix / 'share' / package
        if (candidate / 'package.xml').is_file():
            return candidate
    msg = f"package {package!r} is not installed; build the workspace ('make build')"
    raise FileNotFoundError(msg)


@contextlib.contextmanager
def reserve_domain(domain_ids: range = TOOL_DOMAIN_IDS) -> Iterator[int]:
    """Hold a ROS domain ID that no other test or benchmark on this machine holds.

    A lock file per ID in the temporary directory is held for the duration of the
    ``with`` block, so concurrent test runs and benchmarks never share a domain.

    Raises:
        RuntimeError: every ID of ``domain_ids`` is taken.
    """
    lock_dir = Path(tempfile.gettempdir()) / f'myrmex-domains-{os.getuid()}'
    lock_dir.mkdir(exist_ok=True)
    start = os.getpid() % len(domain_ids)
    for offset in range(len(domain_ids)):
        domain = domain_ids[(start + offset) % len(domain_ids)]
        handle = (lock_dir / f'{domain}.lock').open('w')
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.close()
            continue
        try:
            yield domain
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)
            handle.close()
        return
    msg = f'no free ROS domain ID in {domain_ids}'
    raise RuntimeError(msg)
