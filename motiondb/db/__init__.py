"""The published database: table schemas, the dataset-wide tables, the DuckDB index and the query
language.
"""
