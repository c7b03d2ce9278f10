# the result table is csv or parquet.
extends: ../../scenarios/paper_2d.yaml
output:
  format: xlsx
