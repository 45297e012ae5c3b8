# Copyright 2026 rdsr_model developers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

from glob import glob
from xml.etree import ElementTree

from setuptools import find_packages, setup

package_name = 'rdsr_model'

setup(
    name=package_name,
    version=ElementTree.parse('package.xml').getroot().findtext('version').strip(),
    packages=find_packages(exclude=['test', 'benchmarks']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/data', glob('data/*.csv')),
        ('share/' + package_name + '/examples', glob('examples/*.yaml')),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
        ('share/' + package_name + '/rviz', glob('rviz/*.rviz')),
        ('share/' + package_name + '/rosdep', glob('rosdep/*.yaml')),
    ],
    python_requires='>=3.10',
    install_requires=[
        'setuptools',
        'numpy>=1.24',
        'scipy>=1.10',
        'pyyaml>=6',
        'matplotlib>=3.6',
        'rosbags>=0.10',
    ],
    extras_require={
        'fast': ['numba>=0.58'],
        'ros': [
            'ros-jazzy-rclpy[fastrtps]',
            'ros-rcl-interfaces',
            'ros-builtin-interfaces',
            'ros-jazzy-std-msgs',
            'ros-jazzy-geometry-msgs',
            'ros-jazzy-sensor-msgs',
            'ros-jazzy-diagnostic-msgs',
            'ros-jazzy-visualization-msgs',
            'ros-jazzy-nav-msgs',
        ],
        'test': ['pytest>=7', 'pytest-xdist>=3'],
        'study': ['pyelastica>=0.3'],
        'batch': ['dask>=2023.1', 'distributed>=2023.1'],
        'docs': ['sphinx>=7', 'myst-parser>=2', 'sphinx-argparse>=0.4'],
    },
    zip_safe=True,
    maintainer='rdsr_model developers',
    maintainer_email='dev@rdsr-model.local',
    description='GVS statics of rod-driven soft continuum robots.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'rdsr_model = rdsr_model.cli:main',
            'model_node = rdsr_model.nodes.model_node:main',
            'sensor_node = rdsr_model.nodes.sensor_node:main',
            'estimator_node = rdsr_model.nodes.estimator_node:main',
            'inverse_node = rdsr_model.nodes.inverse_node:main',
            'sim_node = rdsr_model.nodes.sim_node:main',
            'controller_node = rdsr_model.nodes.controller_node:main',
        ]
    },
)
