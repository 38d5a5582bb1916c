"""Reads three of `taxel ingest`'s topic tables with pyarrow, polars and DuckDB, as they are, and
prints as JSON what each saw (sums of a float64 struct field, a float32 list, a uint16 field of
structs in lists in lists (XELA taxels), the int64 log times after the time given as the second
argument, and a uint32 header field, all byte-stream split), how
pyarrow says the leaves are encoded and which carry min/max statistics (as DuckDB prints them),
for tests/cli_ingest.rs to compare with the truth."""
import json
import sys

import duckdb
import polars as pl
import pyarrow.compute as pc
import pyarrow.parquet as pq

topics = sys.argv[1]
t0 = int(sys.argv[2])
wrench = f"{topics}/ft_sensor.wrench.parquet"
grid = f"{topics}/xela.force_grid.parquet"
xela = f"{topics}/xServTopic.parquet"

arrow_wrench = pq.read_table(wrench).flatten().flatten()
arrow_grid = pq.read_table(grid).column("data").combine_chunks()
polars_wrench = pl.read_parquet(wrench).select(pl.col("wrench").struct.field("force").struct.field("x").sum()).item()
polars_grid = pl.read_parquet(grid).select(pl.col("data").explode().cast(pl.Float64).sum()).item()
arrow_taxels = pq.read_table(xela).column("sensors").combine_chunks().flatten().field("taxels").flatten().field("x")
polars_taxels = pl.read_parquet(xela).select(pl.col("sensors").explode().struct.field("taxels").explode().struct.field("x").cast(pl.Int64).sum()).item()
polars_times = pl.read_parquet(wrench).select((pl.col("log_time").cast(pl.Int64) - t0).sum()).item()
polars_seq = pl.read_parquet(wrench).select(pl.col("header").struct.field("seq").cast(pl.Int64).sum()).item()
con = duckdb.connect()
duck_wrench = con.sql(f"SELECT SUM(wrench.force.x) FROM read_parquet('{wrench}')").fetchall()[0][0]
duck_times = con.sql(f"SELECT SUM(epoch_ns(log_time) - {t0}) FROM read_parquet('{wrench}')").fetchall()[0][0]
duck_seq = con.sql(f"SELECT SUM(header.seq) FROM read_parquet('{wrench}')").fetchall()[0][0]
duck_taxels = con.sql(f"SELECT SUM(t.x) FROM (SELECT UNNEST(s.taxels) AS t FROM (SELECT UNNEST(sensors) AS s FROM read_parquet('{xela}')))").fetchall()[0][0]
duck_grid = con.sql(f"SELECT SUM(CAST(v AS DOUBLE)) FROM (SELECT UNNEST(data) AS v FROM read_parquet('{grid}'))").fetchall()[0][0]


def encodings(path):
    meta = pq.ParquetFile(path).metadata.row_group(0)
    return {meta.column(i).path_in_schema: list(meta.column(i).encodings) for i in range(meta.num_columns)}


def statistics(path):
    # DuckDB's view of the footer: pyarrow leaves float min/max out of its statistics.
    rows = con.sql(f"SELECT path_in_schema, stats_min_value, stats_max_value FROM parquet_metadata('{path}') WHERE row_group_id = 0").fetchall()
    return {name.replace(", ", "."): None if low is None else [low, high] for name, low, high in rows}


print(json.dumps({
    "pyarrow": {
        "force_x": pc.sum(arrow_wrench.column("wrench.force.x")).as_py(),
        "grid": pc.sum(pc.cast(arrow_grid.flatten(), "float64")).as_py(),
        "log_time": pc.sum(pc.subtract(pc.cast(arrow_wrench.column("log_time"), "int64"), t0)).as_py(),
        "seq": pc.sum(pc.cast(arrow_wrench.column("header.seq"), "int64")).as_py(),
        "taxel_x": pc.sum(pc.cast(arrow_taxels, "int64")).as_py(),
    },
    "polars": {"force_x": polars_wrench, "grid": polars_grid, "log_time": polars_times, "seq": polars_seq, "taxel_x": polars_taxels},
    "duckdb": {"force_x": duck_wrench, "grid": duck_grid, "log_time": int(duck_times), "seq": int(duck_seq), "taxel_x": int(duck_taxels)},
    "encodings": {**encodings(wrench), **encodings(grid), **encodings(xela)},
    "statistics": {**statistics(wrench), **statistics(grid)},
}))
