"""Test harnesses that ship with the package for the demo, the tests and the benchmarks.

``crossing``: a DDS client that runs poses through a ``tire_enveloping`` node (in this process
or as the ``tire_enveloping_node`` executable) and collects its three outputs by stamp. The
node (``tire_enveloping.ros``) never imports anything from here.
"""
