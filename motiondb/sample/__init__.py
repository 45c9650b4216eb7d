"""The bundled synthetic sample dataset, with known ground truth."""
