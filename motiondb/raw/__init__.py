"""The raw dataset: its schemas and loader, and the ingestion stage that turns one motion's raw
files into per-motion tables and its manifest.
"""
