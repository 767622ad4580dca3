# Copyright 2026 The tecpush_ros Authors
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

"""Build script of the tecpush_ros ament_python package."""

from glob import glob

from setuptools import find_packages, setup

package_name = 'tecpush_ros'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml') + glob('config/*.xml')),
        ('share/' + package_name + '/config/scenarios', glob('config/scenarios/*.yaml')),
        ('share/' + package_name + '/launch', glob('tecpush_ros/launch/*.launch.py')),
    ],
    install_requires=['setuptools'],
    extras_require={'ray': ['ray']},
    zip_safe=True,
    maintainer='tecpush_ros maintainers',
    maintainer_email='maintainers@tecpush-ros.invalid',
    description='Object re-orientation by two-edge-contact pushing along a circular path.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'tec_selector = tecpush_ros.nodes.tec_selector:main',
            'pybullet_sim = tecpush_ros.nodes.pybullet_sim:main',
            'pose_tracker = tecpush_ros.nodes.pose_tracker:main',
            'pusher = tecpush_ros.nodes.pusher:main',
            'friction_estimator = tecpush_ros.nodes.friction_estimator:main',
            'reorient = tecpush_ros.nodes.reorient:main',
            'demo = tecpush_ros.tools.demo:main',
            'bench = tecpush_ros.bench.cli:main',
            'estimate_friction = tecpush_ros.tools.estimate_friction:main',
            'trial_report = tecpush_ros.tools.trial_report:main',
            'sweep = tecpush_ros.bench.sweep:main',
        ],
    },
)
