"""The plant: the bench's parameters and the equations of the cylinder, friction, valve, spool, loads, sensors and filters."""
