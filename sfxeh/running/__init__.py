"""Drivers that hold handlers: SFX over time, fault injection and campaigns.

Owns the perceptual process (:mod:`.process`), fault models (:mod:`.faults`) and fault
injection (:mod:`.injection`), campaigns (:mod:`.campaign`), their tallies (:mod:`.tally`) and
threshold sweeps (:mod:`.sweep`), and one sensor-module function tried alone (:mod:`.trial`).
A handler never knows its driver.

May import: every layer below it (:mod:`sfxeh.common` to :mod:`sfxeh.render`).
"""
