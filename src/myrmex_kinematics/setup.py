"""Build script of the myrmex_kinematics ament_python package."""

from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = 'myrmex_kinematics'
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
    package_data={PACKAGE: ['py.typed', 'data/*']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        *_share('config'),
        *_share('launch'),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='Myrmex developers',
    maintainer_email='dev@myrmex.invalid',
    description=(
        'Whole-body kinematic model of the Myrmex hexapod (Bachega et al., IEEE Access '
        '2023): leg FK/IK/Jacobians, body rates, stability margins, robot description and '
        'URDF. Pure Python and numpy.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'generate_urdf = myrmex_kinematics.urdf:main',
        ],
    },
)
