"""Importing this module makes the process ignore SIGINT (Ctrl-C): for the sweep's pool processes.

:class:`cargo_opt.analysis.sweep` has the forkserver of its process pool
preload this module, before the forkserver records the signal handlers that
every process it forks restores: so each worker ignores Ctrl-C from its first
instruction, while it imports and unpickles, not only once a pool initializer
runs. Ctrl-C reaches the whole process group; the parent alone decides what
it means (finish the started points, then end the workers).
"""

import signal

signal.signal(signal.SIGINT, signal.SIG_IGN)
