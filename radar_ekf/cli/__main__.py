"""``python -m radar_ekf.cli`` is the ``radar-ekf`` command, as ``python -m radar_ekf`` is."""

from radar_ekf.entry import run_as_module

run_as_module()
