"""The static website: what it shows, the pages, the 3D player data, charts and example queries."""
