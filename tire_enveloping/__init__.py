"""tire_enveloping: tandem-cam effective road plus rubber effects, for ROS 2 vehicle-dynamics pipelines."""

__version__ = "0.1.0"
