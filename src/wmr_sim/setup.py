from glob import glob

from setuptools import find_packages, setup

package_name = 'wmr_sim'

setup(
    name=package_name,
    version='0.2.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Wmr maintainers',
    maintainer_email='maintainers@users.noreply.wmr.example',
    description='Differential-drive robot and DC-motor simulator nodes, MCAP recording and replay.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'motor = wmr_sim.motor_node:main',
            'robot = wmr_sim.robot_node:main',
            'record = wmr_sim.record_node:main',
            'replay = wmr_sim.replay_node:main',
            'world = wmr_sim.world_node:main',
        ],
    },
)
