"""Unit conversions used at the edges (problem files, plots, summaries).

Inside the toolkit everything is SI (m, s, rad, rad/s, N, W, J). Degrees, rpm and
watt-hours appear only where a person reads or writes a number, and are named so
(``_deg``, ``_rpm``, ``_Wh``).
"""

import math

DEG = math.pi / 180.0          # rad per degree
RPM = 2.0 * math.pi / 60.0     # rad/s per revolution per minute
J_PER_WH = 3600.0              # joules per watt-hour
