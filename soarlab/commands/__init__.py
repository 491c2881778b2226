"""One module per ``soarlab`` sub-command; each exposes ``register(subparsers)``.

Heavy imports (matplotlib, jsbsim, pandas) stay inside the handlers so that ``--help`` is instant.
"""
