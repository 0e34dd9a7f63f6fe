"""Generation on a tiny Llama built in the test: prefix cache and batching change nothing but speed."""
from __future__ import annotations

import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("peft")


from agent.llm.generate import Generator  # noqa: E402
from agent.llm.model import load_model  # noqa: E402

PREFIX = "Below is an instruction. ### Instruction: plan the ego's trajectory. ### Input:"
PROMPTS = [PREFIX + " speed 5.2 m/s, light red. ### Response:",
           PREFIX + " speed 1.0 m/s. ### Response:",
           PREFIX + " poses [2.5, -0.3, 0.01], [5.1, -0.6, 0.02] turn left turn right. ### Response:"]


@pytest.fixture(scope="module")
def lm(tiny_base):
    return load_model(tiny_base, dtype="float32", device="cpu")


def _texts(generations):
    return [(g.text, g.generated_tokens, g.finish) for g in generations]


def test_prefix_cached_generation_equals_uncached(lm):
    plain, cached = Generator(lm), Generator(lm, prefix=PREFIX)
    assert len(cached.prefix_ids) > 10
    for prompt in PROMPTS:
        assert _texts(cached.generate(prompt, max_new_tokens=24)) == _texts(plain.generate(prompt, max_new_tokens=24))
    assert _texts(cached.generate(PROMPTS, max_new_tokens=24)) == _texts(plain.generate(PROMPTS, max_new_tokens=24))


@pytest.mark.parametrize("prefix", [None, PREFIX])
def test_batched_left_padded_generation_equals_one_by_one(lm, prefix):
    gen = Generator(lm, prefix=prefix)
    alone = [gen.generate(p, max_new_tokens=24)[0] for p in PROMPTS]
    batch = gen.generate(PROMPTS, max_new_tokens=24)
    assert _texts(batch) == _texts(alone)
    assert [g.prompt_tokens for g in batch] == [g.prompt_tokens for g in alone]
    assert len({g.prompt_tokens for g in batch}) == 3  # the prompts really differ in length
    assert all(g.latency_s > 0 for g in batch)


def test_stop_criterion_ends_each_row_early(lm):
    gen = Generator(lm)
    full = gen.generate(PROMPTS, max_new_tokens=24)
    stopped = gen.generate(PROMPTS, max_new_tokens=24, stop=lambda text: len(text) >= 8)
    for long, short in zip(full, stopped):
        assert short.finish == "stop" and len(short.text) >= 8
        assert short.generated_tokens < long.generated_tokens and long.text.startswith(short.text)
    text = full[0].text
    word = text[len(text) // 2:len(text) // 2 + 1]
    by_string = gen.generate(PROMPTS[0], max_new_tokens=24, stop=word)[0]
    assert by_string.finish == "stop" and word in by_string.text and text.startswith(by_string.text)


def test_logits_hook_sees_only_generated_ids_and_constrains(lm):
    gen = Generator(lm, prefix=PREFIX)
    allowed = lm.tokenizer(" red", add_special_tokens=False)["input_ids"][0]
    word = lm.tokenizer.decode([allowed])
    lengths = []

    def only_one_token(generated, scores):
        lengths.append(generated.shape[1])
        banned = torch.full_like(scores, float("-inf"))
        banned[:, allowed] = 0
        return scores + banned

    out = gen.generate(PROMPTS[:2], max_new_tokens=5, logits_hook=only_one_token)
    assert lengths == [0, 1, 2, 3, 4]
    assert [g.text for g in out] == [word * 5] * 2 and all(g.finish == "length" for g in out)


def test_a_prompt_without_the_prefix_is_refused(lm):
    with pytest.raises(ValueError, match="cached prefix"):
        Generator(lm, prefix=PREFIX).generate("speed 5.2 m/s", max_new_tokens=4)


def test_sampling_follows_the_seed(lm):
    gen = Generator(lm)
    torch.manual_seed(3)
    first = gen.generate(PROMPTS[0], max_new_tokens=16, temperature=1.0)[0].text
    torch.manual_seed(3)
    again = gen.generate(PROMPTS[0], max_new_tokens=16, temperature=1.0)[0].text
    assert first == again
