"""A plain forward pass of a Llama-architecture model over a preallocated key/value cache, for many rows at once.

The tokens of all rows go through the linear layers as one packed matrix; attention runs row by row over the row's
own slot of the cache (its length and causal mask are the row's own). On one thread (the planner's setting for small
models) a row's numbers are the same whether it runs alone or beside other rows, bit for bit (checked by the tests):
the packed matrix has at least MIN_ROWS rows (padding tokens in a scratch slot fill it up; below that torch picks a
matrix-vector kernel whose sums run in another order), and nothing mixes rows but the matrix products, whose
per-row results do not depend on the other rows. (With several threads the products split the rows among the
threads, and a row's last bits may depend on its neighbours.) The model's own weights are used: each linear layer's
weight (q/k/v and gate/up fused into one) is stored transposed, input by output, and the model's modules are pointed
at views of it, so nothing is copied: torch's product with an input-by-output right-hand side takes 10-25 % less
time than with the output-by-input layout for the 4-64 rows of a decoding pass, with the same numbers (see
BENCHMARKS.md). Only the output head is copied, transposed.
"""
from __future__ import annotations

import torch
import torch.nn.functional as F

MIN_ROWS = 4  # rows of every matrix product (torch's matrix-vector kernels below this sum in another order)


def supports(model) -> bool:
    """Whether the lean pass computes this model: a Llama-architecture causal LM with default rotary embeddings,
    no biases and SiLU (the bundled compact model, SmolLM2)."""
    if type(model).__name__ != "LlamaForCausalLM":  # a PeftModel with its adapter not merged is not
        return False
    config = model.config
    rope = getattr(config, "rope_parameters", None) or {}
    return (rope.get("rope_type", "default") == "default" and not config.attention_bias and not config.mlp_bias
            and config.hidden_act == "silu" and getattr(config, "pretraining_tp", 1) == 1)


def _fuse(modules: list[torch.nn.Linear]) -> torch.Tensor:
    """One (input, output) matrix for one or several linear layers of the same input (`x @ it` gives their outputs
    side by side); the layers' weights become views of it."""
    fused = torch.cat([m.weight.detach() for m in modules], dim=0).t().contiguous()
    start = 0
    for m in modules:
        rows = m.weight.shape[0]
        m.weight.data = fused[:, start:start + rows].t()
        start += rows
    return fused


class _Layer:
    def __init__(self, layer):
        attn, mlp = layer.self_attn, layer.mlp
        self.norm_in = layer.input_layernorm.weight.detach()
        self.norm_post = layer.post_attention_layernorm.weight.detach()
        self.qkv = _fuse([attn.q_proj, attn.k_proj, attn.v_proj])
        self.o = _fuse([attn.o_proj])
        self.gate_up = _fuse([mlp.gate_proj, mlp.up_proj])
        self.down = _fuse([mlp.down_proj])


class LeanLlama:
    """The forward pass of `model` (a loaded LlamaForCausalLM, eval mode) with a cache of `slots` rows of
    `capacity` tokens each (both grown on demand, never per token)."""

    def __init__(self, model, slots: int = 1, capacity: int = 0):
        if not supports(model):
            raise ValueError(f"the lean forward pass does not compute a {type(model).__name__}")
        config = model.config
        inner = model.model
        self.dtype = inner.embed_tokens.weight.dtype
        self.device = inner.embed_tokens.weight.device
        self.heads = config.num_attention_heads
        self.kv_heads = config.num_key_value_heads
        self.head_dim = getattr(config, "head_dim", None) or config.hidden_size // self.heads
        self.eps = config.rms_norm_eps
        self.max_positions = config.max_position_embeddings
        self.embed = inner.embed_tokens.weight.detach()
        self.head = model.lm_head.weight.detach().t().contiguous()  # (hidden, vocab)
        self.norm_final = inner.norm.weight.detach()
        self.layers = [_Layer(layer) for layer in inner.layers]
        self.scale = self.head_dim ** -0.5
        theta = config.rope_parameters["rope_theta"]
        self.inv_freq = 1.0 / (theta ** (torch.arange(0, self.head_dim, 2, dtype=torch.float) / self.head_dim))
        self.slots = 0
        self.capacity = 0
        self.keys: list[torch.Tensor] = []
        self.values: list[torch.Tensor] = []
        self.reserve(slots, capacity or min(self.max_positions, 1024))

    # ------------------------------------------------------------ the cache
    def reserve(self, slots: int, capacity: int) -> None:
        """Room for `slots` rows of `capacity` tokens (one more slot is the padding tokens' scratch); rows already
        in the cache keep their contents."""
        capacity = min(max(capacity, self.capacity), self.max_positions)
        slots = max(slots, self.slots)
        if slots == self.slots and capacity == self.capacity:
            return
        shape = (slots + 1, self.kv_heads, capacity, self.head_dim)
        keys = [torch.zeros(shape, dtype=self.dtype, device=self.device) for _ in self.layers]
        values = [torch.zeros(shape, dtype=self.dtype, device=self.device) for _ in self.layers]
        for old, new in zip(self.keys + self.values, keys + values):
            new[:self.slots, :, :self.capacity] = old[:self.slots]
        self.keys, self.values = keys, values
        self.slots, self.capacity = slots, capacity
        positions = torch.arange(capacity, dtype=torch.float)
        freqs = positions[:, None] * self.inv_freq[None, :]
        emb = torch.cat((freqs, freqs), dim=-1)
        self.cos = emb.cos().to(self.dtype).to(self.device)
        self.sin = emb.sin().to(self.dtype).to(self.device)
        causal = torch.ones(capacity, capacity, dtype=torch.bool, device=self.device).tril()
        self.mask = torch.zeros(capacity, capacity, dtype=self.dtype, device=self.device).masked_fill(
            ~causal, float("-inf"))  # additive: the same numbers as a boolean mask, without converting it per call

    def copy_slot(self, source: int, target: int, length: int) -> None:
        """Copy the first `length` cached tokens of one slot into another (a cached prefix into a new row)."""
        for cache in self.keys + self.values:
            cache[target, :, :length] = cache[source, :, :length]

    @property
    def scratch(self) -> int:
        return self.slots

    # ------------------------------------------------------------ the pass
    def _norm(self, x: torch.Tensor, weight: torch.Tensor) -> torch.Tensor:
        x32 = x.to(torch.float32)
        x32 = x32 * torch.rsqrt(x32.pow(2).mean(-1, keepdim=True) + self.eps)
        return weight * x32.to(x.dtype)

    @staticmethod
    def _rotate(x: torch.Tensor, cos: torch.Tensor, sin: torch.Tensor) -> torch.Tensor:
        half = x.shape[-1] // 2
        return x * cos + torch.cat((-x[..., half:], x[..., :half]), dim=-1) * sin

    @torch.no_grad()
    def forward(self, segments: list[tuple[int, int, list[int]]]) -> torch.Tensor:
        """Feed each (slot, start, tokens): the tokens go into the slot's cache from position `start` on, attending
        to the slot's first start + len(tokens) positions. Returns the last hidden states (after the final norm)
        of every fed token, packed in the order given: shape (tokens, hidden)."""
        tokens, slots, positions = [], [], []
        for slot, start, ids in segments:
            tokens += ids
            slots += [slot] * len(ids)
            positions += range(start, start + len(ids))
        n = len(tokens)
        pad = max(0, MIN_ROWS - n)
        tokens += [0] * pad
        slots += [self.scratch] * pad
        positions += range(pad)
        tokens_t = torch.tensor(tokens, device=self.device)
        slots_t = torch.tensor(slots, device=self.device)
        positions_t = torch.tensor(positions, device=self.device)
        cos, sin = self.cos[positions_t][:, None, :], self.sin[positions_t][:, None, :]
        x = self.embed[tokens_t]
        rows = n + pad
        hq, hk, d = self.heads * self.head_dim, self.kv_heads * self.head_dim, self.head_dim
        gqa = self.heads != self.kv_heads
        for layer, keys, values in zip(self.layers, self.keys, self.values):
            h = self._norm(x, layer.norm_in)
            qkv = h @ layer.qkv
            qk = self._rotate(qkv[:, :hq + hk].view(rows, self.heads + self.kv_heads, d), cos, sin)
            q, k = qk[:, :self.heads], qk[:, self.heads:]
            keys[slots_t, :, positions_t] = k
            values[slots_t, :, positions_t] = qkv[:, hq + hk:].view(rows, self.kv_heads, d)
            attn = torch.zeros(rows, self.heads, d, dtype=x.dtype, device=x.device)
            offset = 0
            for slot, start, ids in segments:
                m, end = len(ids), start + len(ids)
                mask = None if m == 1 else self.mask[start:end, :end]
                out = F.scaled_dot_product_attention(
                    q[offset:offset + m].transpose(0, 1)[None], keys[slot, :, :end][None], values[slot, :, :end][None],
                    attn_mask=mask, scale=self.scale, enable_gqa=gqa)
                attn[offset:offset + m] = out[0].transpose(0, 1)
                offset += m
            x = x + attn.view(rows, hq) @ layer.o
            h = self._norm(x, layer.norm_post)
            gate, up = (h @ layer.gate_up).chunk(2, dim=-1)
            x = x + (F.silu(gate) * up) @ layer.down
        return self._norm(x[:n], self.norm_final)

    def logits(self, hidden: torch.Tensor, head: torch.Tensor | None = None) -> torch.Tensor:
        """Scores of `hidden` (rows of forward's output) against the output embedding, or against `head` (its
        columns of some tokens, head_rows: the scores of only those tokens, the same numbers as the full product's
        columns)."""
        head = self.head if head is None else head
        n = hidden.shape[0]
        if n < MIN_ROWS:
            hidden = torch.cat([hidden, hidden.new_zeros(MIN_ROWS - n, hidden.shape[1])])
        return (hidden @ head)[:n].float()


def head_rows(lean: LeanLlama, ids: torch.Tensor) -> torch.Tensor:
    """The output embedding of these token ids, transposed like LeanLlama.head (for logits over an allowed set)."""
    return lean.head[:, ids.to(lean.head.device)].contiguous()


def cache_bytes(lean: LeanLlama) -> int:
    """Memory of the key/value cache."""
    return sum(t.numel() * t.element_size() for t in lean.keys + lean.values)

