"""``python -m radar_ekf`` is the ``radar-ekf`` command."""

from radar_ekf.entry import main

main()
