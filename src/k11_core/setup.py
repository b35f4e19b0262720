from glob import glob

from setuptools import find_packages, setup

package_name = 'k11_core'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    # data/fault_catalogue.yaml beside the module too: fault_catalogue_data.catalogue_path().
    package_data={package_name: ['data/*.yaml', 'data/*/*.yaml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml', 'k11_core/data/fault_catalogue.yaml']),
        ('share/' + package_name + '/scenarios', glob('k11_core/data/scenarios/*.yaml')),
        ('share/' + package_name + '/missions', glob('k11_core/data/missions/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='K11 testbed maintainers',
    maintainer_email='maintainers@k11-testbed.org',
    description='ROS-free core library of the K11 PDM testbed.',
    license='Apache-2.0',
    tests_require=['pytest'],
)
