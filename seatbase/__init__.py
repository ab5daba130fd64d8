"""The shared base of every layer: one-line input errors, atomic files, units, the shipped data
and the compiled-kernel cache. It imports nothing of ``fitting``, ``sysid``, ``design`` or
``activeseat``."""
