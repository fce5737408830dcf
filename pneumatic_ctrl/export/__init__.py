"""What leaves the toolbox: the sampled controller as C99, the plant as an FMI 2.0 FMU.

Both are translated from the Python equations the simulations run
(:mod:`~pneumatic_ctrl.export.translate`); ``docs/deploy.rst`` says how and
what subset the equations keep to.
"""
