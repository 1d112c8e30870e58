"""`hairc batch SPEC -o DIR`: datasets of styles on Dask (docs/BATCH.md).

    spec.py      the spec file: parsed and checked with positioned diagnostics (E08xx); the
                 items it defines, each drawn from its own seeded streams
    item.py      one item on a worker: compile, grow, write its files, measure the strands
    manifest.py  the dataset folder: the spec's record, the journal and the manifest (JSON
                 Lines), the files' hashes, what a rerun may keep, the dataset card
    runner.py    the client: a LocalCluster or an existing scheduler, a bounded window of
                 items in flight, rows streamed to disk as they come
    command.py   the command line (`hairc batch`)

An item is defined by its base style and the `--set` texts drawn for it, so its files are the
bytes a single `hairc build` with those settings writes (`hairc batch SPEC --item K --print`
shows the command), whatever the number of workers and the order they finish in."""
