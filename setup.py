"""ament_python package uv_navigation: executables in lib/uv_navigation, data in share/."""

from glob import glob

from setuptools import setup

PACKAGE = 'uv_navigation'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=['uv_common', 'uv_sim', 'uv_sim.tools', 'uv_planning', 'uv_control'],
    data_files=[
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE}']),
        (f'share/{PACKAGE}', ['package.xml']),
        (f'share/{PACKAGE}/config', glob('config/*.yaml') + glob('config/*.rviz')),
        (f'share/{PACKAGE}/config/scenes', glob('config/scenes/*.yaml')),
        (f'share/{PACKAGE}/doc', ['doc/interfaces.md']),
        (f'share/{PACKAGE}/config/3d', glob('config/3d/*.yaml')),
        (f'share/{PACKAGE}/config/scenes/3d', glob('config/scenes/3d/*.yaml')),
        (f'share/{PACKAGE}/config/scenes/moving', glob('config/scenes/moving/*.yaml')),
        (f'share/{PACKAGE}/config/scenes/long', glob('config/scenes/long/*.yaml')),
    ],
    install_requires=['setuptools', 'numpy', 'scipy', 'pyyaml', 'numba', 'rosbags', 'matplotlib',
                      'mcap'],  # bag_reindex reads killed recordings with mcap's StreamReader
    extras_require={'test': ['pytest', 'pytest-timeout', 'ruff', 'mcap-ros2-support'],
                    # run_campaign only (the nodes never import them)
                    'campaign': ['dask[distributed]', 'pandas', 'pyarrow', 'tqdm']},
    zip_safe=True,
    maintainer='uv_navigation developers',
    maintainer_email='uv-navigation@example.com',
    description='A* + dynamic window path planning and a PD path regulator for an underwater vehicle',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'vehicle_sim = uv_sim.entry:vehicle_sim',
            'mapper = uv_planning.entry:mapper',
            'planner = uv_planning.entry:planner',
            'regulator = uv_control.entry:regulator',
            'run_scenario = uv_sim.entry:run_scenario',
            'bag_record = uv_sim.entry:bag_record',
            'bag_play = uv_sim.entry:bag_play',
            'bag_reindex = uv_sim.entry:bag_reindex',
            'plot_run = uv_sim.entry:plot_run',
            'run_campaign = uv_sim.entry:run_campaign',
        ],
    },
)
