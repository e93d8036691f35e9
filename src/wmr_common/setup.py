from setuptools import find_packages, setup

package_name = 'wmr_common'

# A library package: no executables, nothing installed under share/ but the ament index entry
# and package.xml (what colcon and `ros2 pkg` need to find it).
setup(
    name=package_name,
    version='0.2.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Wmr maintainers',
    maintainer_email='maintainers@users.noreply.wmr.example',
    description='What every wmr node shares: parameter specs and their rclpy binder, the node '
                'entry point, stamps and geometry helpers.',
    license='Apache-2.0',
)
