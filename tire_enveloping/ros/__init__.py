"""ROS 2 side of tire_enveloping: the node, message conversion, diagnostics, a DDS client.

``node``: the ``tire_enveloping`` node (console script ``tire_enveloping_node``); its module
docstring documents every behaviour. ``convert``: messages <-> model types. ``diagnostics``:
the /diagnostics report. ``crossing``: a small DDS client that runs poses through a node.
Nothing here is imported by the model core, so the offline tools work without rclpy.
"""
