"""The fuzz harness: generators and mutators of ``.tg`` inputs (hypothesis strategies), the oracle
that runs one input through every entry point, a sandbox that keeps a hang or a crash from
stopping a campaign, a minimiser for what it finds, and the campaign itself.

tests/test_fuzz.py runs a small deterministic sample; benchmarks/fuzz.py runs the long campaign
and writes its figures into docs/reliability.md."""
