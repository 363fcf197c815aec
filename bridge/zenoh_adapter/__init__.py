"""The Zenoh adapter: robots driven through hardware bridges, the run's events published, a
follower that rebuilds a run from them, and a reference bridge that behaves like hardware
(protocol: docs/zenoh.md)."""
