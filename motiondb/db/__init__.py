"""The published database: table schemas, the dataset-wide tables, the DuckDB index, the query
language and the search that runs it on the index.
"""
