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
    except ImportError as e:
        raise UserError(f"ONNX export needs onnx: pip install 'qlearn[export]' ({e})") from None
    helper, TensorProto = onnx.helper, onnx.TensorProto
    obs, nodes = _input(spec, onnx)
    inits: list[Any] = []
    x = nodes[-1].output[0] if nodes else "observation"
    for k, (w, b) in enumerate(layers):
        last, one_hot = k == len(layers) - 1, bool(spec["one_hot"])
        x = _layer(onnx, k, w, b, x, nodes, inits, last=last, one_hot=one_hot)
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


def _input(spec: dict[str, Any], onnx: Any) -> tuple[Any, list[Any]]:
    """The graph's input ``observation``, and a Flatten node where it has more than one
    axis."""
    helper, shape = onnx.helper, tuple(int(d) for d in spec["shape"])
    if spec["one_hot"]:
        return helper.make_tensor_value_info("observation", onnx.TensorProto.INT64, ["batch"]), []
    obs = helper.make_tensor_value_info("observation", onnx.TensorProto.FLOAT, ["batch", *shape])
    if len(shape) == 1:
        return obs, []
    return obs, [helper.make_node("Flatten", ["observation"], ["flat"], axis=1)]


def _layer(onnx: Any, k: int, w: Any, b: Any, x: str, nodes: list[Any], inits: list[Any], *,
           last: bool, one_hot: bool) -> str:  # fmt: skip
    """Layer ``k``'s nodes and weights appended to ``nodes`` and ``inits``; the name of
    its output."""
    make, tensor = onnx.helper.make_node, onnx.numpy_helper.from_array
    w32, b32 = np.asarray(w, np.float32), np.asarray(b, np.float32)
    out = "q_values" if last else f"h{k}"
    if k == 0 and one_hot:  # a one-hot input picks one column of the weights
        inits += [tensor(np.ascontiguousarray(w32.T), "W0_rows"), tensor(b32, "b0")]
        nodes += [make("Gather", ["W0_rows", x], ["picked"], axis=0),
                  make("Add", ["picked", "b0"], [out + "_pre"])]  # fmt: skip
    else:
        inits += [tensor(w32, f"W{k}"), tensor(b32, f"b{k}")]
        nodes.append(make("Gemm", [x, f"W{k}", f"b{k}"], [out + "_pre"], transB=1))
    nodes.append(make("Identity" if last else "Relu", [out + "_pre"], [out]))
    return out
