"""Release archives: planning and writing them, their documents, and checking a release."""
