from glob import glob

from setuptools import find_packages, setup

package_name = 'wmr_control'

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
    description='Go-to-goal controller node with the 15 selectable thesis control laws, '
                'and a NavigateToPose navigator over it and the planner.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'controller = wmr_control.controller_node:main',
            'navigator = wmr_control.navigator_node:main',
        ],
    },
)
