"""ament_python package tire_enveloping.

Builds with colcon (``colcon build``) on a ROS 2 Jazzy machine and installs with
plain ``pip install -e .`` into the project's venv (``make setup``).
"""

from glob import glob

from setuptools import find_packages, setup

package_name = 'tire_enveloping'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', sorted(glob('config/*.yaml'))),
    ],
    # Keep this minimal: the ROS parts (rclpy, messages) come from ROS, not from here,
    # and the venv's pinned versions are in requirements.txt.
    install_requires=['setuptools', 'numpy', 'scipy', 'PyYAML'],
    zip_safe=True,
    maintainer='tire_enveloping maintainers',
    maintainer_email='maintainer@example.com',
    description='Asymmetric tyre enveloping: tandem-cam effective road and vertical force '
    'with stress softening, as a ROS 2 node and an offline tool.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'tire_enveloping_node = tire_enveloping.ros.node:main',
            'tire_enveloping_vehicle = tire_enveloping.ros.vehicle:main',
            'tire-enveloping = tire_enveloping.cli.main:main',
            'tire_enveloping_rigid_ring = tire_enveloping.cli.rigid_ring:main',
        ],
    },
)
