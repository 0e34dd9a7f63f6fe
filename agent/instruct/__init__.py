"""The InstructChain: prompt settings, Scene -> text, the chain labeller and the parser of model output."""
