from setuptools import find_packages, setup

package_name = 'k11_inprocess'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml', 'README.md']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='K11 testbed maintainers',
    maintainer_email='maintainers@k11-testbed.org',
    description="K11's in-process engine: the project's own nodes' cores stepped in one "
                "process with the graph's block semantics and the same records.",
    license='Apache-2.0',
)
