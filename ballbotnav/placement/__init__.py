"""Policy placement: verified control policies laid along a route (``ballbotnav place``).

A layer above :mod:`ballbotnav.execution`: placement verifies what it places by simulating it.
"""
