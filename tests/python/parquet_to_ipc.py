"""Reads Parquet files with pyarrow and writes each back as an Arrow IPC file beside it
(`NAME.parquet.arrow`), so that a test can compare what pyarrow read with the truth.

usage: parquet_to_ipc.py FILE.parquet...
"""
import sys

import pyarrow as pa
import pyarrow.parquet as pq

for path in sys.argv[1:]:
    table = pq.read_table(path)
    with pa.ipc.new_file(f"{path}.arrow", table.schema) as writer:
        writer.write_table(table)
