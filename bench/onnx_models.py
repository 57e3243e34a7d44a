"""ONNX exports of the project's own TGM and MDM (the committed weights,
the same architecture burn runs: post-norm transformer encoder, GELU (erf),
4 heads), plus a numpy reference of the same forward pass to check them.

Used by ort_native.py (ONNX Runtime, native) and ort_web/ (onnxruntime-web).
A development tool, not a test: `python3 bench/onnx_models.py` writes
bench/out/{tgm,mdm}.onnx and prints the ORT-vs-numpy check.
"""
import json
import math
import os
import sys

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper
from safetensors import safe_open

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OUT = os.path.join(ROOT, "bench", "out")
PAST, FUTURE = 10, 45


def load(name):
    f = safe_open(os.path.join(ROOT, "weights", f"{name}.safetensors"), "np")
    params = {k[len("param."):]: f.get_tensor(k).astype(np.float32) for k in f.keys() if k.startswith("param.")}
    return params, json.loads(f.metadata()["config"])


def sinusoids(length, d):
    """burn's PositionalEncoding (max timescale 10 000)."""
    pos = np.arange(length, dtype=np.float32)[:, None]
    k = np.arange(0, d, 2, dtype=np.float32)
    div = np.exp(-k * (math.log(10000.0) / d)).astype(np.float32)
    out = np.zeros((length, d), dtype=np.float32)
    out[:, 0::2] = np.sin(pos * div)
    out[:, 1::2] = np.cos(pos * div)
    return out


class Graph:
    def __init__(self, params):
        self.p, self.nodes, self.inits, self.n = params, [], [], 0

    def name(self, base):
        self.n += 1
        return f"{base}_{self.n}"

    def const(self, value, base="c"):
        name = self.name(base)
        self.inits.append(numpy_helper.from_array(np.asarray(value), name))
        return name

    def op(self, kind, inputs, **attrs):
        out = self.name(kind.lower())
        self.nodes.append(helper.make_node(kind, inputs, [out], **attrs))
        return out

    def linear(self, x, prefix):
        w = self.const(self.p[f"{prefix}.weight"], prefix + ".w")
        y = self.op("MatMul", [x, w])
        if f"{prefix}.bias" in self.p:
            y = self.op("Add", [y, self.const(self.p[f"{prefix}.bias"], prefix + ".b")])
        return y

    def layer_norm(self, x, prefix):
        return self.op("LayerNormalization", [x, self.const(self.p[f"{prefix}.gamma"]), self.const(self.p[f"{prefix}.beta"])], axis=-1, epsilon=1e-5)

    def encoder(self, x, cfg, tokens):
        d, h = cfg["d_model"], cfg["heads"]
        dk = d // h
        shape = self.const(np.array([1, tokens, h, dk], dtype=np.int64))
        flat = self.const(np.array([1, tokens, d], dtype=np.int64))
        scale = self.const(np.array(1.0 / math.sqrt(dk), dtype=np.float32))
        for i in range(cfg["layers"]):
            pre = f"encoder.layers.{i}"
            heads = lambda name, perm: self.op("Transpose", [self.op("Reshape", [self.linear(x, f"{pre}.mha.{name}"), shape])], perm=perm)
            q, k, v = heads("query", [0, 2, 1, 3]), heads("key", [0, 2, 3, 1]), heads("value", [0, 2, 1, 3])
            scores = self.op("Mul", [self.op("MatMul", [q, k]), scale])
            ctx = self.op("MatMul", [self.op("Softmax", [scores], axis=-1), v])
            ctx = self.op("Reshape", [self.op("Transpose", [ctx], perm=[0, 2, 1, 3]), flat])
            x = self.layer_norm(self.op("Add", [x, self.linear(ctx, f"{pre}.mha.output")]), f"{pre}.norm_1")
            hdn = self.linear(x, f"{pre}.pwff.linear_inner")
            erf = self.op("Erf", [self.op("Mul", [hdn, self.const(np.array(1 / math.sqrt(2), dtype=np.float32))])])
            hdn = self.op("Mul", [self.op("Mul", [hdn, self.const(np.array(0.5, dtype=np.float32))]), self.op("Add", [erf, self.const(np.array(1.0, dtype=np.float32))])])
            x = self.layer_norm(self.op("Add", [x, self.linear(hdn, f"{pre}.pwff.linear_outer")]), f"{pre}.norm_2")
        return x

    def model(self, inputs, output, out_shape):
        g = helper.make_graph(self.nodes, "smg", [helper.make_tensor_value_info(n, TensorProto.FLOAT, s) for n, s in inputs], [helper.make_tensor_value_info(output, TensorProto.FLOAT, out_shape)], self.inits)
        m = helper.make_model(g, opset_imports=[helper.make_opsetid("", 17)])
        m.ir_version = 8
        onnx.checker.check_model(m)
        return m


def tgm_model():
    p, cfg = load("tgm")
    g = Graph(p)
    d, tokens = cfg["d_model"], 2 + PAST + FUTURE
    un = lambda x: g.op("Unsqueeze", [x, g.const(np.array([1], dtype=np.int64))])
    x = g.op("Concat", [un(g.linear("skill", "skill")), g.linear("past", "past"), un(g.linear("goal", "goal")), g.linear("noise", "noise")], axis=1)
    x = g.op("Add", [x, g.const(sinusoids(tokens, d)[None])])
    x = g.encoder(x, cfg, tokens)
    x = g.op("Slice", [x, g.const(np.array([2 + PAST], dtype=np.int64)), g.const(np.array([tokens], dtype=np.int64)), g.const(np.array([1], dtype=np.int64))])
    return g.model([("skill", [1, 6]), ("past", [1, PAST, 8]), ("goal", [1, 8]), ("noise", [1, FUTURE, 8])], g.linear(x, "out"), [1, FUTURE, 8]), cfg


def mdm_model():
    p, cfg = load("mdm")
    g = Graph(p)
    d, tokens = cfg["d_model"], 2 + FUTURE + PAST + FUTURE
    un = lambda x: g.op("Unsqueeze", [x, g.const(np.array([1], dtype=np.int64))])
    t = g.linear("time", "time_in")
    t = g.linear(g.op("Mul", [t, g.op("Sigmoid", [t])]), "time_out")
    x = g.op("Concat", [un(t), un(g.linear("skill", "skill")), g.linear("trajectory", "trajectory"), g.linear("past", "past"), g.linear("x_t", "noisy")], axis=1)
    x = g.op("Add", [x, g.const(sinusoids(tokens, d)[None])])
    x = g.encoder(x, cfg, tokens)
    x = g.op("Slice", [x, g.const(np.array([tokens - FUTURE], dtype=np.int64)), g.const(np.array([tokens], dtype=np.int64)), g.const(np.array([1], dtype=np.int64))])
    inputs = [("x_t", [1, FUTURE, 168]), ("time", [1, d]), ("skill", [1, 6]), ("trajectory", [1, FUTURE, 8]), ("past", [1, PAST, 168])]
    return g.model(inputs, g.linear(x, "out"), [1, FUTURE, 168]), cfg


# numpy reference of the same forward pass (burn's semantics)
def np_linear(p, x, pre):
    y = x @ p[f"{pre}.weight"]
    return y + p[f"{pre}.bias"] if f"{pre}.bias" in p else y


def np_ln(p, x, pre):
    m = x.mean(-1, keepdims=True)
    v = ((x - m) ** 2).mean(-1, keepdims=True)
    return (x - m) / np.sqrt(v + 1e-5) * p[f"{pre}.gamma"] + p[f"{pre}.beta"]


def np_encoder(p, cfg, x):
    from math import erf
    verf = np.vectorize(erf)
    d, h = cfg["d_model"], cfg["heads"]
    dk = d // h
    for i in range(cfg["layers"]):
        pre = f"encoder.layers.{i}"
        split = lambda y: y.reshape(y.shape[0], h, dk).transpose(1, 0, 2)
        q, k, v = (split(np_linear(p, x, f"{pre}.mha.{n}")) for n in ("query", "key", "value"))
        s = q @ k.transpose(0, 2, 1) / math.sqrt(dk)
        s = np.exp(s - s.max(-1, keepdims=True))
        s /= s.sum(-1, keepdims=True)
        ctx = (s @ v).transpose(1, 0, 2).reshape(x.shape[0], d)
        x = np_ln(p, x + np_linear(p, ctx, f"{pre}.mha.output"), f"{pre}.norm_1")
        hd = np_linear(p, x, f"{pre}.pwff.linear_inner")
        hd = hd * 0.5 * (1 + verf(hd / math.sqrt(2)))
        x = np_ln(p, x + np_linear(p, hd, f"{pre}.pwff.linear_outer"), f"{pre}.norm_2")
    return x


def np_mdm(inputs):
    p, cfg = load("mdm")
    d = cfg["d_model"]
    t = np_linear(p, inputs["time"], "time_in")
    t = np_linear(p, t / (1 + np.exp(-t)), "time_out")
    x = np.concatenate([t, np_linear(p, inputs["skill"], "skill"), np_linear(p, inputs["trajectory"][0], "trajectory"), np_linear(p, inputs["past"][0], "past"), np_linear(p, inputs["x_t"][0], "noisy")])
    x = np_encoder(p, cfg, x + sinusoids(x.shape[0], d))
    return np_linear(p, x[-FUTURE:], "out")[None]


def mdm_inputs(rng):
    d = 256
    k = np.arange(0, d, 2)
    w = np.exp(-(k / d) * math.log(10000.0))
    time = np.zeros((1, d), dtype=np.float32)
    time[0, 0::2], time[0, 1::2] = np.sin(3 * w), np.cos(3 * w)
    skill = np.zeros((1, 6), dtype=np.float32)
    skill[0, 0] = 1
    return {"x_t": rng.standard_normal((1, FUTURE, 168)).astype(np.float32), "time": time, "skill": skill, "trajectory": rng.standard_normal((1, FUTURE, 8)).astype(np.float32), "past": rng.standard_normal((1, PAST, 168)).astype(np.float32)}


def tgm_inputs(rng):
    skill = np.zeros((1, 6), dtype=np.float32)
    skill[0, 0] = 1
    return {"skill": skill, "past": rng.standard_normal((1, PAST, 8)).astype(np.float32), "goal": rng.standard_normal((1, 8)).astype(np.float32), "noise": rng.standard_normal((1, FUTURE, 8)).astype(np.float32)}


def export():
    os.makedirs(OUT, exist_ok=True)
    paths = {}
    for name, build in (("tgm", tgm_model), ("mdm", mdm_model)):
        model, _ = build()
        paths[name] = os.path.join(OUT, f"{name}.onnx")
        onnx.save(model, paths[name])
    return paths


if __name__ == "__main__":
    import onnxruntime as ort
    paths = export()
    rng = np.random.default_rng(0)
    inputs = mdm_inputs(rng)
    got = ort.InferenceSession(paths["mdm"], providers=["CPUExecutionProvider"]).run(None, inputs)[0]
    want = np_mdm(inputs)
    print(f"wrote {paths['tgm']} and {paths['mdm']}; MDM ORT vs numpy reference: max |diff| = {np.abs(got - want).max():.2e}")
    sys.exit(0 if np.abs(got - want).max() < 1e-3 else 1)
