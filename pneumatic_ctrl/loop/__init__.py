"""The closed loop: the scenario, the references, and the loop assembled from the blocks."""
