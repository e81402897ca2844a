"""The math of every layer as plain functions: `*_forward(...) -> (out, cache)`, `*_backward(dout, cache)`."""
