# SPDX-License-Identifier: Apache-2.0
"""Build script (ament_python): installs the package, its config, sample bags and executables."""

from glob import glob
import os

from setuptools import find_packages, setup

package_name = 'vibtx_ros'


def _tree(src, dst):
    """List (install_dir, [files]) pairs for every folder below ``src``."""
    pairs = []
    for root, _dirs, files in os.walk(src):
        paths = [os.path.join(root, f) for f in files if not f.startswith('.')]
        if paths:
            pairs.append((os.path.join(dst, os.path.relpath(root, src)), paths))
    return pairs


setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    package_data={package_name: ['py.typed']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/config/security', glob('config/security/*.xml')),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
    ] + _tree('bags', 'share/' + package_name + '/bags'),
    python_requires='>=3.10',
    install_requires=[
        'numpy>=1.24',
        # < 1.17: scipy 1.17 rewrites every scipy.signal docstring at import (array-API
        # capability notes, scipy PR #24024): `import scipy.signal` 1.34-1.44 s -> 2.55-2.84 s
        # measured side by side here, paid by every node start and command; 1.16.3 passes
        # the whole suite
        'scipy>=1.10,<1.17',
        'pyyaml>=6',
        'rosbags>=0.11',
        'mcap>=1.1',       # bagio.write (MCAP writer), bagio.read (MCAP summary)
        'lz4>=4',          # bagio.mcap: lz4 chunks
        'zstandard>=0.20',  # bagio.mcap, bagio.read, bagio.write: zstd chunks and messages
        'isal>=1.0',       # bagio.mcap: chunk CRCs 3x faster than zlib (optional at run time)
        'matplotlib>=3.6',
        'pyuff>=2.4',
        'threadpoolctl>=3.1',  # vibtx_ros.blas: the product's BLAS thread policy
    ],
    extras_require={
        'ros': [
            'ros-jazzy-rclpy[fastrtps]',
            'ros-jazzy-common-interfaces',
        ],
        'test': [
            'pytest>=7',
            'pytest-timeout',
            'pytest-xdist',  # the suite runs on a worker per core plus one (.ci/test)
            'pytest-cov',
            'hypothesis',
            'ruff',
            'colcon-core',
            'colcon-ros',
            'colcon-python-setup-py',
            'colcon-package-selection',
            'colcon-bash',
            'ros-jazzy-ament-index-python',
            'dask[distributed]',
            'mcap-ros2-support',  # independent MCAP writer (CDR encoder) for bagio tests
        ],
        'bench': [
            'sdynpy',
        ],
    },
    zip_safe=True,
    maintainer='vibtx_ros maintainers',
    maintainer_email='maintainers@vibtx-ros.invalid',  # placeholder: package.xml says why
    description='Tractor-implement vibration transmission models, seat predictor and analyzer',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'seat_predictor = vibtx_ros.nodes.entry:seat_predictor',
            'seat_predictor_lifecycle = vibtx_ros.nodes.entry:seat_predictor_lifecycle',
            'transmissibility_analyzer = vibtx_ros.nodes.entry:transmissibility_analyzer',
            'vibtx = vibtx_ros.cli:run',
        ],
    },
)
