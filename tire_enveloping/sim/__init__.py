"""A reference rigid-ring tyre simulator peer for the ``tire_enveloping`` node (closed loop).

:mod:`.rigid_ring`: the ring/rim dynamics (pure numpy) and the ROS 2 peer node
(``tire_enveloping_rigid_ring``); :mod:`.closed_loop`: runs node + peer and records every topic
(:func:`tire_enveloping.sim.closed_loop.run_closed_loop`). A reference peer for testing the
node in its simulation loop, not MF-Swift. Nothing is imported here, so that
``python -m tire_enveloping.sim.rigid_ring`` runs cleanly.
"""
