import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
GENERATED_SEEDS = (6, 8)  # generated networks the tests build: a T/Y junction (plain XML) and a grid (netgenerate)


def run_cli(*args: str, env: dict | None = None, timeout: float = 300) -> subprocess.CompletedProcess:
    """Run the sumo-drive CLI in a fresh process (libsumo allows one simulation per process)."""
    return subprocess.run([sys.executable, "-m", "sumo_drive.cli", *args], capture_output=True, text=True,
                          cwd=REPO, env={**os.environ, **(env or {})}, timeout=timeout)


@pytest.fixture
def cli():
    return run_cli


@pytest.fixture(scope="session")
def tiny_compact_model(tmp_path_factory) -> Path:
    """An untrained compact model (hidden 32, one layer) for the fixture samples, with its prompts file."""
    import shutil

    from agent.instruct.settings import load_prompts
    from agent.llm.compact import CompactShape, build_compact_model

    settings = load_prompts(REPO / "prompts" / "compact.yaml")
    data = tmp_path_factory.mktemp("compact_data")
    shutil.copy(REPO / "tests" / "fixtures" / "compact_samples.jsonl", data / "train.jsonl")
    out = tmp_path_factory.mktemp("compact_model")
    build_compact_model(data, settings, out, CompactShape(hidden=32, layers=1, heads=2, intermediate=64))
    shutil.copy(settings.path, out / "prompts.yaml")
    return out


@pytest.fixture(scope="session")
def tiny_base(tmp_path_factory) -> Path:
    """A tiny random Llama with a byte-level BPE tokenizer (tests/tiny_models.py)."""
    pytest.importorskip("transformers")
    pytest.importorskip("peft")
    from tests.tiny_models import model_dir

    return model_dir(tmp_path_factory.mktemp("tiny_base"))


@pytest.fixture(scope="session")
def generated_networks(tmp_path_factory) -> dict[int, Path]:
    """seed -> folder of the generated networks of GENERATED_SEEDS (built once per session; needs eclipse-sumo)."""
    pytest.importorskip("sumo")
    from eval.netgen.generator import generate, prepare_folder

    out = tmp_path_factory.mktemp("generated")
    prepare_folder(out, held_out=False)
    return {seed: out / generate(seed, out)["name"] for seed in GENERATED_SEEDS}
