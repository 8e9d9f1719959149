"""Build script of the myrmex_description ament_python package."""

from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = 'myrmex_viz'
HERE = Path(__file__).resolve().parent


def _share(folder: str, pattern: str = '*') -> list[tuple[str, list[str]]]:
    """Install every file below ``folder`` under ``share/<package>/<folder>``, with sub-folders."""
    groups: dict[str, list[str]] = {}
    for path in sorted((HERE / folder).rglob(pattern)):
        if path.is_file() and '__pycache__' not in path.parts:
            rel = path.relative_to(HERE)
            groups.setdefault(str(Path('share', PACKAGE, rel.parent)), []).append(str(rel))
    return sorted(groups.items())


setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    package_data={PACKAGE: ['py.typed']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        *_share('config'),
        *_share('layouts'),
        *_share('rviz'),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='Myrmex developers',
    maintainer_email='dev@myrmex.invalid',
    description='Foxglove WebSocket server node, Foxglove layout and RViz config of Myrmex.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'foxglove_server = myrmex_viz.nodes.foxglove_server:main',
        ],
    },
)
