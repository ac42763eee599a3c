"""Device drivers: the robot's and the sensor hub's protocols, their clients and emulators.

* :mod:`.arcos` — the P3-AT's ARCOS protocol, sans I/O (codec, units, odometry).
* :mod:`.transport` — byte streams over pyserial URLs (the only pyserial importer);
  :mod:`.link` — the driver base (reader thread, writes, timeouts, logging).
* :mod:`.p3at` — the P3-AT client (handshake, SIPs, safety stop, reconnection), with
  :mod:`.p3at_types`, :mod:`.p3at_state` and :mod:`.p3at_connect`.
* :mod:`.backend` — :class:`~core.drivers.backend.P3ATRobot`, the hardware ``Robot``.
* :mod:`.hub` — the sensor hub's line protocol, client and emulator.
* :mod:`.emulator` — the emulated P3-AT on :mod:`core.sim`, and the TCP / pty servers.
* :mod:`.errors` — the exception tree of the package.
"""
