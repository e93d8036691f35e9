"""wmr_control: the thesis's go-to-goal control laws and the controller node."""
