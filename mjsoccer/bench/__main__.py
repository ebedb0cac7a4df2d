"""``python -m mjsoccer.bench``: see `mjsoccer.bench.speed`."""

import sys

from mjsoccer.bench import speed

sys.exit(speed.main())
