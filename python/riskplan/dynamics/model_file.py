"""The model file (JSON, format ``riskplan.residual/1``): weights, input
normalisation, architecture, format version, Lipschitz bound and the rover
parameters the model was trained with. Python (JAX) and C++ (Eigen,
``cpp/src/dynamics/residual_network.cpp``) both read it; no Python is needed
on the C++ side."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from riskplan import _core
from riskplan.errors import RiskplanError
from riskplan.files import read_json, write_json_atomic

FORMAT = "riskplan.residual/1"


def default_model_path() -> Path:
    """The small trained model shipped inside the package."""
    return Path(str(resources.files("riskplan") / "models" / "default_model.json"))


@dataclass(frozen=True)
class RoverModelFile:
    """A loaded model: ``rover`` (RoverParams), effective ``weights`` [(W (out, in), b (out,))],
    input ``mean``/``std`` (2,), ``output_scale``, ``lipschitz_bound``, and free ``metadata``."""

    rover: "_core.RoverParams"
    weights: tuple
    mean: np.ndarray
    std: np.ndarray
    output_scale: float
    lipschitz_bound: float
    hidden: tuple
    metadata: dict = field(default_factory=dict, compare=False)
    source: str = "<memory>"

    def to_document(self) -> dict:
        return {
            "format": FORMAT,
            "architecture": {"input": 2, "hidden": list(self.hidden), "output": 4, "activation": "tanh"},
            "input_normalization": {"mean": np.asarray(self.mean).tolist(), "std": np.asarray(self.std).tolist()},
            "layers": [{"W": np.asarray(W).tolist(), "b": np.asarray(b).tolist()} for W, b in self.weights],
            "output_scale": float(self.output_scale),
            "lipschitz_bound": float(self.lipschitz_bound),
            "rover": self.rover.to_dict(),
            "metadata": self.metadata,
        }

    def save(self, path) -> Path:
        """Write the model file atomically (riskplan.files)."""
        return write_json_atomic(path, self.to_document())

    def core(self) -> "_core.ModelFile":
        """The same model through the C++ reader (validates it the C++ way too)."""
        return _core.parse_model_json(json.dumps(self.to_document()))

    def rover_model(self) -> "_core.RoverModel":
        """The C++ RoverModel (nominal + residual, RK4)."""
        return _core.RoverModel(self.core())


def _fail(source, problem):
    raise RiskplanError(f"{source}: {problem}")


def parse_model(doc, source: str = "<memory>") -> RoverModelFile:
    """Validate a model document; a wrong shape or version is refused with its reason."""
    if not isinstance(doc, dict):
        _fail(source, "model: expected a JSON object")
    fmt = doc.get("format")
    if fmt != FORMAT:
        _fail(source, f"model: unsupported format {fmt!r} (this version reads {FORMAT!r})")
    try:
        core = _core.parse_model_json(json.dumps(doc))  # the C++ checks, one rule for both languages
    except ValueError as e:
        _fail(source, str(e))
    layers = tuple((np.asarray(l["W"], dtype=float), np.asarray(l["b"], dtype=float)) for l in doc["layers"])
    norm = doc["input_normalization"]
    return RoverModelFile(
        rover=core.rover, weights=layers, mean=np.asarray(norm["mean"], float), std=np.asarray(norm["std"], float),
        output_scale=float(doc["output_scale"]), lipschitz_bound=float(doc["lipschitz_bound"]),
        hidden=tuple(int(h) for h in doc["architecture"]["hidden"]), metadata=dict(doc.get("metadata", {})),
        source=source,
    )


def load_model(path=None) -> RoverModelFile:
    """Read a model file (default: the bundled model)."""
    path = Path(path) if path is not None else default_model_path()
    return parse_model(read_json(path, "model file"), str(path))
