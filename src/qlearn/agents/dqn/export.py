"""A trained DQN's greedy network as ONNX (the ``export`` extra: onnx), to run where
neither torch nor qlearn is: onnxruntime, a browser, a phone.

The graph is written out layer by layer with ``onnx.helper`` (Gemm and Relu, or for
a Discrete observation a Gather of the first layer's rows), so it holds nothing but
the network: one input ``observation`` (a batch: float32 (N, *shape), or int64 (N,)
state indices), two outputs ``q_values`` (N, A) and ``action`` (N,), the argmax of
each row, ties to the first as NumPy's. An env's action mask is not part of the
graph: where an env masks actions, mask ``q_values`` before the argmax.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from qlearn._version import __version__
from qlearn.errors import UserError

OPSET = 17
IR_VERSION = 8  # the oldest that opset 17 allows, for older runtimes


def greedy_onnx(layers: list[tuple[np.ndarray, np.ndarray]], spec: dict[str, Any],
                metadata: dict[str, Any]) -> bytes:  # fmt: skip
    """The serialized ONNX model of an MLP's ``layers`` ((out, in) weights and biases,
    as ``nn.Linear`` holds them) for observations of ``spec`` (``training.network_spec``).

    Parameters
    ----------
    layers : list of (ndarray, ndarray)
        Each layer's weights (out, in) and biases (out,).
    spec : dict
        The network spec: shape, one_hot, n_inputs, n_actions.
    metadata : dict
        Written into the model's metadata_props as JSON (one key each).

    Returns
    -------
    bytes

    Raises
    ------
    UserError
        onnx is not installed.

    Examples
    --------
    >>> w1, b1 = np.eye(2, dtype=np.float32), np.zeros(2, np.float32)
    >>> spec = {"shape": (2,), "one_hot": False, "n_inputs": 2, "n_actions": 2}
    >>> len(greedy_onnx([(w1, b1)], spec, {"env_id": "demo"})) > 0
    True
    """
    try:
        import onnx  # the export extra's gate
        from onnx import TensorProto, helper, numpy_helper
    except ImportError as e:
        raise UserError(f"ONNX export needs onnx: pip install 'qlearn[export]' ({e})") from None
    nodes, inits = [], []
    one_hot, shape = bool(spec["one_hot"]), tuple(spec["shape"])
    if one_hot:
        obs = helper.make_tensor_value_info("observation", TensorProto.INT64, ["batch"])
    else:
        obs = helper.make_tensor_value_info(
            "observation", TensorProto.FLOAT, ["batch", *[int(d) for d in shape]]
        )
    x = "observation"
    if not one_hot and len(shape) != 1:
        nodes.append(helper.make_node("Flatten", [x], ["flat"], axis=1))
        x = "flat"
    for k, (w, b) in enumerate(layers):
        w32, b32 = np.asarray(w, np.float32), np.asarray(b, np.float32)
        out = "q_values" if k == len(layers) - 1 else f"h{k}"
        if k == 0 and one_hot:  # a one-hot input picks one column of the weights
            inits += [numpy_helper.from_array(np.ascontiguousarray(w32.T), "W0_rows"),
                      numpy_helper.from_array(b32, "b0")]  # fmt: skip
            nodes += [helper.make_node("Gather", ["W0_rows", x], ["picked"], axis=0),
                      helper.make_node("Add", ["picked", "b0"], [out + "_pre"])]  # fmt: skip
        else:
            inits += [numpy_helper.from_array(w32, f"W{k}"), numpy_helper.from_array(b32, f"b{k}")]
            nodes.append(helper.make_node("Gemm", [x, f"W{k}", f"b{k}"], [out + "_pre"], transB=1))
        if out == "q_values":
            nodes.append(helper.make_node("Identity", [out + "_pre"], [out]))
        else:
            nodes.append(helper.make_node("Relu", [out + "_pre"], [out]))
        x = out
    nodes.append(helper.make_node("ArgMax", ["q_values"], ["action"], axis=1, keepdims=0))
    n_actions = int(spec["n_actions"])
    outputs = [
        helper.make_tensor_value_info("q_values", TensorProto.FLOAT, ["batch", n_actions]),
        helper.make_tensor_value_info("action", TensorProto.INT64, ["batch"]),
    ]
    graph = helper.make_graph(nodes, "qlearn_dqn_greedy", [obs], outputs, initializer=inits)
    model = helper.make_model(
        graph, opset_imports=[helper.make_opsetid("", OPSET)], producer_name="qlearn",
        producer_version=__version__, ir_version=IR_VERSION,
    )  # fmt: skip
    for key, value in metadata.items():
        entry = model.metadata_props.add()
        entry.key, entry.value = key, json.dumps(value)
    onnx.checker.check_model(model, full_check=True)
    return bytes(model.SerializeToString())
