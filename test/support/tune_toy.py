"""A toy controller plugin for the tuner's test: FT with a collective bias 0.02 (k_1 - 3) rad,
so that the tracking error is smallest at the known optimum k_1 = 3 (``controller.k[0]``).

``TUNE_TOY_SIGINT_AT=N`` (the interruption test): the N-th ``reset`` in this process (one
per run) sends SIGINT to the process itself, so a tuning on one process is interrupted at
a known point mid-tuning, however fast or slow the machine is."""
from __future__ import annotations

import os
import signal

import numpy as np

from heli_ft_control.control.controllers import FtController


class BiasedFt:
    name = "biased_ft"
    uses_estimate = False
    tunables = ({"name": "controller.k[0]", "low": 0.5, "high": 10.0, "log": True},)

    resets = 0

    def reset(self, model, params, dt):
        BiasedFt.resets += 1
        if BiasedFt.resets == int(os.environ.get("TUNE_TOY_SIGINT_AT", "0")):
            os.kill(os.getpid(), signal.SIGINT)
        self.inner = FtController()
        self.inner.reset(model, params, dt)
        self.bias = 0.02 * (params.k[0] - 3.0)

    def compute(self, t, state, reference, estimate=None):
        u = np.array(self.inner.compute(t, state, reference, None))
        u[0] += self.bias
        return u
