"""Start the model and sensor nodes with config/params.yaml."""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch_ros.actions import Node


def generate_launch_description():
    params = os.path.join(get_package_share_directory('rdsr_model'), 'config', 'params.yaml')
    return LaunchDescription([
        Node(package='rdsr_model', executable='model_node', name='model_node', parameters=[params]),
        Node(package='rdsr_model', executable='sensor_node', name='sensor_node', parameters=[params]),
    ])
