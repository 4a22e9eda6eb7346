"""Plug-in laws that misbehave, for the corpus (tests/bad_inputs/cases.toml, ``law-*``) and
tests/test_reports/test_hardening.py: each is a stiffness-like law that, once the run has
begun (t > 0.01 s), blocks, exits or kills its own process.  ``Calm`` behaves (the run beside
them that must go on)."""

import os
import sys
import time

import numpy as np

from scenarios.controllers import Controller, Gain


class _Spring(Controller):
    # the gains of rp-stiffness.toml, so that its file serves with only its law replaced
    gains = {
        "K_p": Gain("task", "N/m", "stiffness", 300.0),
        "K_F": Gain("task", "m/N", "force gain (unused)", 0.0),
    }

    def law(self, u):
        if u.t > 0.01:
            self.misbehave()
        e = self.task.error(self.setup.x_D, u.x)
        return u.J.T @ (self.K["K_p"] @ e), np.empty(0)

    def misbehave(self):
        """What the law does once the run has begun: nothing here (``Calm``); each
        misbehaving law below overrides it."""


class Calm(_Spring):
    name = "calm"


class Sleepy(_Spring):
    name = "sleepy"

    def misbehave(self):
        time.sleep(3600)


class Exits(_Spring):
    name = "exits"

    def misbehave(self):
        sys.exit(0)


class Dies(_Spring):
    name = "dies"

    def misbehave(self):
        os._exit(0)
