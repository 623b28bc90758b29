"""The robot runtime: a sense–decide–act loop that runs the controller at the broadcast rate
over hardware-abstract interfaces (``hotcold.runtime.protocols``)."""
