"""ROS 2 side of tire_enveloping: the node, message conversion, diagnostics.

``node``: the ``tire_enveloping`` node (console script ``tire_enveloping_node``); its module
docstring documents every behaviour. ``convert``: messages <-> model types. ``diagnostics``:
the /diagnostics report. ``domain``: a random ROS_DOMAIN_ID for isolated runs. The DDS test client that runs poses through a node is
``tire_enveloping.testing.crossing``.
Nothing here is imported by the model core, so the offline tools work without rclpy.
"""
