"""``python -m radar_ekf`` is the ``radar-ekf`` command."""

from radar_ekf.entry import run_as_module

run_as_module()
