"""torch.compile against eager on one block of the lean forward pass (RMS norm + MLP) of a model, in one run.

The block of the first layer runs eagerly and compiled (inductor, dynamic shapes) at the row counts a decoding step
has (4 to 40 tokens), alternately; CPU time per call (median of 200), the compile time, and whether the compiled
block gives the same numbers bit for bit.

    python benchmarks/bench_compile.py --model models/sumo-drive-compact
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", type=Path, default=Path("models/sumo-drive-compact"))
    ap.add_argument("--calls", type=int, default=200)
    args = ap.parse_args()
    import torch
    import torch.nn.functional as F

    from agent.llm.lean import LeanLlama
    from agent.llm.model import load_model

    torch.set_num_threads(1)
    lean = LeanLlama(load_model(args.model, dtype="fp32").model)
    layer = lean.layers[0]

    def block(x):
        h = lean._norm(x, layer.norm_post)
        gate, up = F.linear(h, layer.gate_up).chunk(2, dim=-1)
        return x + F.linear(F.silu(gate) * up, layer.down)

    t0 = time.process_time()
    compiled = torch.compile(block, dynamic=True)
    compiled(torch.randn(10, layer.down.shape[0]))
    result = {"compile_s": round(time.process_time() - t0, 1), "rows": {}}
    for rows in (4, 10, 40):
        x = torch.randn(rows, layer.down.shape[0])
        times = {"eager": [], "compiled": []}
        for _ in range(args.calls):
            for name, f in (("eager", block), ("compiled", compiled)):
                t = time.process_time()
                f(x)
                times[name].append(time.process_time() - t)
        result["rows"][rows] = {name: round(1e6 * sorted(v)[len(v) // 2]) for name, v in times.items()} | {
            "same_numbers": bool(torch.equal(block(x), compiled(x)))}
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
