"""The engines that run a loop: compiled RK4 loops, python-control's interconnection, the hybrid sampled loop, open loop."""
