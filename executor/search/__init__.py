"""The searches the scheduler walks its robots with: distances and walks on the tiles
(walks.py), space-time tracks with reservations (paths.py), and their compiled versions
(c/, loaded by compiled.py). Imports only the core."""
