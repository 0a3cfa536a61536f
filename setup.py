from glob import glob

from setuptools import find_packages, setup

package_name = 'tdirb_ros'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'tools', 'tools.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml') + glob('config/*.csv')),
        ('share/' + package_name + '/bags', glob('bags/README.md')),
    ],
    package_data={package_name: ['data/*.yaml']},
    # The ROS wheels (rclpy, *_msgs) are deliberately NOT listed: apt/colcon users have ROS
    # already; pip users install requirements-ros.txt (see README).
    install_requires=['numpy>=1.26,<3', 'PyYAML>=6.0,<7',
                      'rosbags>=0.11.9,<0.12', 'matplotlib>=3.8,<4', 'setuptools'],
    # Optional: Parquet tables (`tdirb replay --table FILE.parquet`); CSV needs nothing.
    extras_require={'parquet': ['pyarrow>=14'], 'fleet': ['distributed>=2024.1']},
    zip_safe=True,
    maintainer='tdirb_ros maintainers',
    maintainer_email='maintainers@tdirb-ros.invalid',
    description='Internal loads of a tapered double-inner-ring main bearing, live and offline.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'tdirb = tdirb_ros.cli:main',
            'bearing_monitor = tdirb_ros.node:main',
        ],
    },
)
