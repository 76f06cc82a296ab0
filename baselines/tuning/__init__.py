"""Tuning the classical methods: the policies' settings (:mod:`~.sweep`), the tracking laws'
gains (:mod:`~.control_sweep`) and their robustness to a perturbed plant (:mod:`~.robustness`)."""
