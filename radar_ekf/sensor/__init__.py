"""The radar: its noisy range, bearing and elevation of a truth with missed detections
(``measure``), where it sees (``coverage``), each scan's false alarms (``clutter``), and the
measurement and truth files it reads and writes (``measurement_files``). Takes the radar
section, truth arrays and the runs' seeds, never the whole scenario."""
