"""ament_python package setup for rod_rotor_sim.

`colcon build` installs the node executables into ``lib/rod_rotor_sim`` (setup.cfg), where
``ros2 run rod_rotor_sim <node>`` looks; ``pip install .`` puts the same entry points in the
venv's ``bin/``.  Every tool is also reachable through the one front end ``rod-rotor-sim``.
"""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'rod_rotor_sim'

# Node executables: the names `ros2 run rod_rotor_sim <name>` uses (the issue contract).
NODES = {
    'simulator': 'rod_rotor_sim.nodes.simulator:main',
    'analyzer': 'rod_rotor_sim.nodes.analyzer:main',
    'recorder': 'rod_rotor_sim.nodes.recorder:main',
    'replay': 'rod_rotor_sim.nodes.replay:main',
    'monitor': 'rod_rotor_sim.nodes.monitor:main',
    'dashboard': 'rod_rotor_sim.nodes.dashboard:main',
}

# Runtime dependencies, pinned to what the project is tested with (requirements.txt lists the
# same pins; test_packaging.py keeps the two in step).  ``pip install .`` installs them; a colcon
# build on a real ROS 2 install does not install dependencies (ament_python installs with
# --single-version-externally-managed) and uses the system's ROS and rosdep packages instead.
RUNTIME = [
    'numpy==2.4.6',
    'scipy==1.17.1',
    'numba==0.68.1',
    'llvmlite==0.50.0',
    'matplotlib==3.11.2',
    'PyYAML==6.0.4',
    'mcap==1.6.0',
    'mcap-ros2-support==0.6.0',
    'tqdm==4.70.1',
    'psutil==7.2.2',
    'dask[distributed]==2026.11.0',
    'bokeh==3.9.2',
    'pyarrow==26.0.1',        # data sets: Parquet (rod-rotor-sim dataset)
    'scikit-learn==1.9.1',    # data sets: the reference classifier (dataset evaluate)
]
# ROS 2 Jazzy from PyPI wheels, for machines without a ROS install: ``pip install '.[ros]'``.
# (Always the ros-jazzy-* names: the unprefixed ros-* wheels resolve to Kilted.)
ROS_WHEELS = [
    'ros-jazzy-rclpy[fastrtps]==7.1.6',
    'ros-jazzy-common-interfaces==5.3.6',
    'ros-rclpy==7.1.6',
]

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(include=['rod_rotor_sim', 'rod_rotor_sim.*']),
    package_data={'rod_rotor_sim.bearing': ['data/*.npz']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config', glob('config/*.yaml')),
        ('share/' + PACKAGE + '/scenarios', glob('scenarios/*.yaml')),
        ('share/' + PACKAGE + '/datasets', glob('datasets/*.yaml')),
    ],
    python_requires='>=3.10',
    install_requires=RUNTIME,
    extras_require={'ros': ROS_WHEELS},
    zip_safe=False,
    maintainer='rod_rotor_sim developers',
    maintainer_email='rod_rotor_sim@example.org',
    description='Virtual test rig for a rod fastening rotor on finite journal bearings',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [f'{name} = {target}' for name, target in NODES.items()]
        + ['rod-rotor-sim = rod_rotor_sim.cli:main'],
    },
)
