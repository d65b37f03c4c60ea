"""ballbotnav: navigation of shape-accelerated underactuated balancing robots (the ballbot)
by sequential composition of control policies (Nagarajan, Kantor & Hollis).

Conventions (SI throughout: metres, seconds, radians; degrees only where a file field says
so): the configuration is ``q = [theta_x, theta_y, phi_x, phi_y]``; ``phi_x > 0`` tilts the
body's top toward +x (rotation about y), ``theta_x`` is the ball's rotation relative to the
body in the x-z plane, so the ball centre is ``x = r (theta_x + phi_x)``,
``y = r (theta_y + phi_y)``; ``tau = [tau_x, tau_y]`` are the drive torques, the generalized
forces on ``theta``.
"""

__version__ = "0.1.0"
