"""Build script of discus_ros (ament_python; also plain pip)."""

from glob import glob
import os

from setuptools import find_packages, setup

package_name = 'discus_ros'


def files(pattern):
    """Return the files matching ``pattern`` (directories left out)."""
    return [f for f in glob(pattern) if os.path.isfile(f)]


data_files = [
    ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
    ('share/' + package_name, ['package.xml']),
    ('share/' + package_name + '/config', files('config/*')),
]
if files('launch/*'):
    data_files.append(('share/' + package_name + '/launch', files('launch/*')))

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    data_files=data_files,
    install_requires=['setuptools'],
    extras_require={'plot': ['matplotlib'], 'fe': ['pyyeti'], 'control': ['control'],
                    'campaign': ['dask[distributed]', 'matplotlib'], 'bag': ['rosbags'],
                    'view': ['plotly']},
    zip_safe=True,
    maintainer='discus_ros developers',
    maintainer_email='discus-ros@example.com',
    description='Modal synthesis of orbiting space stations (DISCUS) for ROS 2',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'discus = discus_ros.cli:main',
            'modal_server = discus_ros.nodes.modal_server:main',
            'response_node = discus_ros.nodes.response_node:main',
        ],
    },
)
