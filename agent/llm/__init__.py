"""The language model: loading (transformers + peft, local directories only), generation and LoRA fine-tuning."""
import os

os.environ["HF_HUB_OFFLINE"] = "1"  # no model hub: set before any submodule imports huggingface_hub
