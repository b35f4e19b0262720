from glob import glob

from setuptools import find_packages, setup

package_name = 'k11_gs'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml', 'README.md']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/web', glob('web/*')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='K11 testbed maintainers',
    maintainer_email='maintainers@k11-testbed.org',
    description='K11 ground station node: a web page of the graph, with controls.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'gs_node = k11_gs.gs_node:main',
        ],
    },
)
