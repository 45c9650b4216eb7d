"""Videos: probing and sync, face anonymisation, and the web versions the site publishes."""
