"""The instruction dataset for fine-tuning: expert (or on-policy) episodes turned into Alpaca-style JSONL samples,
sharded per episode, merged, deduplicated and split (builder.py)."""
