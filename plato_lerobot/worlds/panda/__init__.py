"""The parts of the Panda tabletop worlds (``worlds/panda/tabletop.py`` puts them together).

- ``robot.py``: the Franka Panda, its 50 Hz operational-space torque controller and the waypoint P-law;
- ``scene.py``: the simulation parameters and the tabletop (slab, walls, optional platforms);
- ``objects.py``: what stands on the table (today a box; a mug or a drawer and cabinet would go here);
- ``geometry.py``: rotation helpers all of them (and the 3D primitives) use.

None of these imports the env, so the primitives and the keyboard player read them freely.
"""
