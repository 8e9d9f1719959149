"""Build script of the myrmex_bringup ament_python package."""

from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = 'myrmex_bringup'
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
        *_share('launch'),
        *_share('config'),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='Myrmex developers',
    maintainer_email='dev@myrmex.invalid',
    description=(
        "The whole Myrmex graph: the launcher, launch files and the paper's "
        'experiments on the simulator.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'myrmex_launch = myrmex_bringup.entry:myrmex_launch',
            'experiments = myrmex_bringup.entry:experiments',
            'teleop_keyboard = myrmex_bringup.nodes.teleop_keyboard:main',
        ],
    },
)
