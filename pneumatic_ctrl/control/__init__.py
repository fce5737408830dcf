"""Control: the controllers, the estimators, their design, and the controller at a sample."""
