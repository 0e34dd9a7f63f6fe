"""Scene -> prompt rendering and InstructChain labelling per frame, on scenes recorded from expert drives.

    python benchmarks/bench_prompt.py [--seconds 30] [--repeats 3]

Per frame: choosing the objects and rendering the input text (what the LLM planner does every call), and labelling
the chain from the expert's 8 s future (what the dataset does), for both bundled prompt files.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from agent.instruct.chain import label_chain  # noqa: E402
from agent.instruct.objects import select_objects  # noqa: E402
from agent.instruct.render import render_input, render_output  # noqa: E402
from agent.instruct.settings import REPO_ROOT, load_prompts  # noqa: E402
from benchmarks.bench_rule_planner import record_drives  # noqa: E402
from eval.dataset.builder import expert_futures  # noqa: E402


def record(seconds: float) -> list[tuple]:
    """(scene, expert future or None) for every planning instant of one expert drive per bundled network."""
    out = []
    for scenes in record_drives(seconds):
        futures = expert_futures(scenes)
        out += [(scene, futures.get(i)) for i, scene in enumerate(scenes)]
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=30.0)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    frames = record(args.seconds)
    for name in ("instructdriver.yaml", "compact.yaml"):
        settings = load_prompts(REPO_ROOT / "prompts" / name)
        render_ms, label_ms = [], []
        for _ in range(args.repeats):
            for scene, future in frames:
                t0 = time.perf_counter()
                objects = select_objects(scene, settings)
                render_input(scene, objects, settings)
                t1 = time.perf_counter()
                render_ms.append(1e3 * (t1 - t0))
                if future is not None:
                    t2 = time.perf_counter()
                    render_output(label_chain(scene, objects, future, settings), future, settings, scene=scene)
                    label_ms.append(1e3 * (time.perf_counter() - t2))
        print(f"{name}: {len(frames)} scenes x {args.repeats}; render input median {np.median(render_ms):.3f} ms "
              f"(p95 {np.percentile(render_ms, 95):.3f}); label chain + render output median "
              f"{np.median(label_ms):.3f} ms (p95 {np.percentile(label_ms, 95):.3f})")


if __name__ == "__main__":
    main()
