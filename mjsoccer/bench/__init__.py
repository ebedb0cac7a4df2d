"""The benchmarks, in one home: ``python -m mjsoccer.bench`` (`speed`: the
rendered env, the projected env and the batched trainer against their bare
limits, and ``--compare-models``), `batched` (the batched simulator against N
and threads: ``python -m mjsoccer.bench.batched``), `perception` (one
frame's perception: ``python -m mjsoccer.bench.perception``) and `sweep`
(a small sweep's throughput, ``--sweep``). Speed targets are checked here,
never by timed tests."""
