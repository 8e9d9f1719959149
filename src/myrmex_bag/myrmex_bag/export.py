"""Export a bag's topics to CSV, and plot body pitch and roll over time to PNG.

CSV: one file per topic (``<topic with / as _>.csv``), one row per message, columns
``log_time_s``, ``stamp_s`` (header stamp, if any) and every scalar field by dotted path.
Plot: pitch and roll in degrees against time in seconds from the first message, from
``imu/data`` orientations (and ``sim/ground_truth`` when the bag has it), like the
attitude figures of the paper's experiments (Figs. 11-16).
"""

from __future__ import annotations

import csv
import math
import os
from pathlib import Path

from .decode import decoder, flatten, quaternion_to_roll_pitch_yaw, stamp_ns
from .errors import BagError
from .reader import BagReader

__all__ = ['attitude_series', 'export_csv', 'plot_attitude']


def _file_name(topic: str) -> str:
    return topic.strip('/').replace('/', '_') + '.csv'


def export_csv(bag_dir: str | os.PathLike[str], out_dir: str | os.PathLike[str],
               topics: list[str] | None = None) -> dict[str, Path]:
    """Write one CSV per topic into ``out_dir``; returns topic -> file.

    Raises:
        BagError: a requested topic is not in the bag.
    """
    reader = BagReader(bag_dir)
    known = reader.topics
    chosen = topics or sorted(known)
    missing = [t for t in chosen if t not in known]
    if missing:
        msg = f'{bag_dir}: no topic {", ".join(missing)}'
        raise BagError(msg)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rows: dict[str, list[dict[str, object]]] = {t: [] for t in chosen}
    for message in reader.messages(chosen):
        decoded = decoder(known[message.topic].type)(message.data)
        stamp = stamp_ns(decoded)
        row: dict[str, object] = {'log_time_s': f'{message.log_time_ns / 1e9:.9f}',
                                  'stamp_s': '' if stamp is None else f'{stamp / 1e9:.9f}'}
        row.update(flatten(decoded))
        rows[message.topic].append(row)
    files: dict[str, Path] = {}
    for topic, topic_rows in rows.items():
        columns: list[str] = []
        for row in topic_rows:
            columns.extend(k for k in row if k not in columns)
        path = out / _file_name(topic)
        with open(path, 'w', newline='', encoding='utf-8') as stream:
            writer = csv.DictWriter(stream, fieldnames=columns or ['log_time_s'])
            writer.writeheader()
            writer.writerows(topic_rows)
        files[topic] = path
    return files


def attitude_series(bag_dir: str | os.PathLike[str], topic: str, t0_ns: int | None = None
                    ) -> tuple[list[float], list[float], list[float]]:
    """``(t_s, roll_deg, pitch_deg)`` of ``topic`` (Imu or Odometry orientations).

    Time is the message's own header stamp (0 included: sim time starts there), the log
    time only for messages without a header, in s from ``t0_ns`` (default: the series'
    first sample); samples are sorted by it. Roll is about ``base_link`` x
    (forward), pitch about y (left).

    Raises:
        BagError: the topic is not in the bag or carries no orientation.
    """
    times, roll, pitch = _attitude(bag_dir, topic)
    origin = (times[0] if times else 0) if t0_ns is None else t0_ns
    return [(t - origin) / 1e9 for t in times], roll, pitch


def _attitude(bag_dir: str | os.PathLike[str], topic: str
              ) -> tuple[list[int], list[float], list[float]]:
    reader = BagReader(bag_dir)
    info = reader.topics.get(topic)
    if info is None:
        msg = f'{bag_dir}: no topic {topic}'
        raise BagError(msg)
    decode = decoder(info.type)
    times: list[int] = []
    roll: list[float] = []
    pitch: list[float] = []
    for message in reader.messages([topic]):
        decoded = decode(message.data)
        q = getattr(decoded, 'orientation', None)
        if q is None and hasattr(decoded, 'pose'):
            q = decoded.pose.pose.orientation
        if q is None:
            msg = f'{topic} ({info.type}) has no orientation'
            raise BagError(msg)
        r, p, _ = quaternion_to_roll_pitch_yaw(q.x, q.y, q.z, q.w)
        stamp = stamp_ns(decoded)
        # A stamp of 0 is a valid sim time (the first samples of a sim run), not a missing
        # one: only messages without a header fall back to the log time.
        times.append(stamp if stamp is not None else message.log_time_ns)
        roll.append(math.degrees(r))
        pitch.append(math.degrees(p))
    order = sorted(range(len(times)), key=times.__getitem__)
    return ([times[i] for i in order], [roll[i] for i in order], [pitch[i] for i in order])


def plot_attitude(bag_dir: str | os.PathLike[str], png: str | os.PathLike[str],
                  topics: list[str] | None = None, title: str = '') -> Path:
    """Plot pitch (top) and roll (bottom), degrees against seconds, for ``topics``.

    Defaults to ``/imu/data`` and, when present, ``/sim/ground_truth``.

    Raises:
        BagError: none of the topics is in the bag.
    """
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    reader = BagReader(bag_dir)
    known = reader.topics
    if topics is None:
        topics = [t for t in known if t.endswith('imu/data') or t.endswith('sim/ground_truth')]
    topics = [t for t in topics if t in known]
    if not topics:
        msg = f'{bag_dir}: no orientation topic to plot (has {", ".join(sorted(known))})'
        raise BagError(msg)
    fig, (ax_pitch, ax_roll) = plt.subplots(2, 1, sharex=True, figsize=(8, 5))
    series = {topic: _attitude(bag_dir, topic) for topic in topics}
    t0 = min((s[0][0] for s in series.values() if s[0]), default=0)
    for topic, (times, roll, pitch) in series.items():
        t = [(x - t0) / 1e9 for x in times]
        ax_pitch.plot(t, pitch, label=topic)
        ax_roll.plot(t, roll, label=topic)
    ax_pitch.set_ylabel('pitch [deg]')
    ax_roll.set_ylabel('roll [deg]')
    ax_roll.set_xlabel('time [s]')
    for ax in (ax_pitch, ax_roll):
        ax.grid(True)
        ax.legend(loc='upper right')
    fig.suptitle(title or f'Body attitude, {Path(bag_dir).name}')
    fig.tight_layout()
    out = Path(png)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out
