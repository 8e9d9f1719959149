"""Build script of the myrmex_control ament_python package."""

from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = 'myrmex_control'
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
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='Myrmex developers',
    maintainer_email='dev@myrmex.invalid',
    description=(
        'IMU fusion, tripod/ripple/wave gait and leg trajectory planner, whole-body '
        'posture controller of Myrmex.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'imu_fusion = myrmex_control.nodes.fusion_node:main',
            'gait_planner = myrmex_control.nodes.gait_node:main',
            'posture_controller = myrmex_control.nodes.posture_node:main',
            'posture_rerun = myrmex_control.rerun:main',
            'leg_odometry = myrmex_control.nodes.odometry_node:main',
        ],
    },
)
