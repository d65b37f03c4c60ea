"""``python -m ballbotnav``."""

from ballbotnav.cli import main

main()
