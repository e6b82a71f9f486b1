"""The files a user hands the program and the files it writes: the one guarded way in for every
input (``inputs``: regular files, a size limit per kind, bounded gzip, UTF-8) and the atomic
way out (``atomic``: staged beside the target and renamed into place)."""
