"""The pure tick: the core that turns one tick's inputs into robot commands, its goal sources, the
rules, scenario scripts and the tick record types. No I/O: the daemon, replay and the benches
wrap it."""
