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
}

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    package_data={'rod_rotor_sim.bearing': ['data/*.npz']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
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
