"""The two-stage prompting pipeline of Section III-B, with a pluggable VLM client.

Stage 1 asks, per component, how many attachment points take a connector and of which type; stage 2 asks
for the exact pairs given stage 1. Answers are parsed strictly: anything but the documented JSON raises
:class:`ExtractionParseError` with what was wrong. Predicted pairs become connection edges of a graph.

Clients: :class:`RecordedClient` replays answers from a JSON file (tests, reproducibility);
:class:`OpenAICompatibleClient` posts to any OpenAI-compatible chat endpoint configured by environment
variables (``CONNECTOR_ENVS_VLM_URL``, ``CONNECTOR_ENVS_VLM_MODEL``, ``CONNECTOR_ENVS_VLM_KEY``). It is never
called by the tests, and nothing calls it unless asked.
"""

from __future__ import annotations

import base64
import json
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path
from typing import Any, Protocol

from ..errors import ConnectorEnvsError
from ..graph import CONNECTION_TYPES, AssemblyGraph, ConnectionEdge, ConnectionInstance
from .steps import Step


class ExtractionParseError(ConnectorEnvsError, ValueError):
    """A model's answer is not in the requested format; the message says what was expected."""


class VLMClient(Protocol):
    def complete(self, prompt: str, images: Sequence[Path], key: str) -> str:
        """Answer ``prompt`` about ``images``; ``key`` names the question (step and stage)."""
        ...


def template(stage: int) -> str:
    return (resources.files("connector_envs.extraction") / "prompts" / f"stage{stage}.txt").read_text()


@dataclass
class RecordedClient:
    """Replays recorded answers: a mapping ``key -> answer`` (keys like ``"chair/3/stage1"``)."""

    answers: Mapping[str, str]

    @classmethod
    def from_file(cls, path: str | os.PathLike[str]) -> RecordedClient:
        return cls(json.loads(Path(path).read_text()))

    def complete(self, prompt: str, images: Sequence[Path], key: str) -> str:
        if key not in self.answers:
            raise KeyError(f"no recorded answer for {key!r}; recorded: {', '.join(sorted(self.answers))}")
        return self.answers[key]


@dataclass
class OpenAICompatibleClient:
    """Chat-completions over HTTP (urllib), images sent as base64 data URLs."""

    url: str
    model: str
    api_key: str = ""
    timeout: float = 300.0

    @classmethod
    def from_env(cls) -> OpenAICompatibleClient:
        missing = [v for v in ("CONNECTOR_ENVS_VLM_URL", "CONNECTOR_ENVS_VLM_MODEL") if not os.environ.get(v)]
        if missing:
            raise RuntimeError(f"set {', '.join(missing)} to use an OpenAI-compatible endpoint")
        return cls(
            os.environ["CONNECTOR_ENVS_VLM_URL"],
            os.environ["CONNECTOR_ENVS_VLM_MODEL"],
            os.environ.get("CONNECTOR_ENVS_VLM_KEY", ""),
        )

    def complete(self, prompt: str, images: Sequence[Path], key: str) -> str:  # pragma: no cover - network
        import urllib.request

        content: list[dict[str, Any]] = [{"type": "text", "text": prompt}]
        for img in images:
            data = base64.b64encode(Path(img).read_bytes()).decode()
            content.append({"type": "image_url", "image_url": {"url": f"data:image/png;base64,{data}"}})
        body = json.dumps({"model": self.model, "messages": [{"role": "user", "content": content}]}).encode()
        req = urllib.request.Request(
            self.url.rstrip("/") + "/chat/completions",
            data=body,
            headers={"Content-Type": "application/json", "Authorization": f"Bearer {self.api_key}"},
        )
        with urllib.request.urlopen(req, timeout=self.timeout) as resp:
            return json.loads(resp.read())["choices"][0]["message"]["content"]


def _json_block(text: str, what: str) -> Any:
    """The JSON in an answer (a ```json fenced block or the bare text)."""
    fenced = re.search(r"```(?:json)?\s*(.*?)```", text, re.S)
    raw = fenced.group(1) if fenced else text
    try:
        return json.loads(raw.strip())
    except json.JSONDecodeError as exc:
        raise ExtractionParseError(f"{what}: expected JSON, got {text[:120]!r} ({exc.msg})") from exc


def parse_stage1(text: str, step: Step) -> dict[str, tuple[int, str]]:
    """``{"1": [2, "dowel"], "2": [2, "dowel"]}`` -> ``{"1": (2, "dowel"), ...}``."""
    data = _json_block(text, "stage 1")
    if not isinstance(data, dict) or set(data) != {"1", "2"}:
        raise ExtractionParseError(f'stage 1: expected an object with keys "1" and "2", got {data!r}')
    out = {}
    for comp, value in data.items():
        if (
            not isinstance(value, list)
            or len(value) != 2
            or isinstance(value[0], bool)
            or not isinstance(value[0], int)
            or value[0] < 0
            or value[1] not in CONNECTION_TYPES
        ):
            raise ExtractionParseError(
                f"stage 1: component {comp}: expected [count >= 0, one of "
                f"{', '.join(CONNECTION_TYPES)}], got {value!r}"
            )
        out[comp] = (value[0], value[1])
    return out


def parse_stage2(text: str, step: Step) -> list[tuple[str, str]]:
    """``[["1B", "2E"], ...]`` -> label pairs, checked against the step's candidates."""
    data = _json_block(text, "stage 2")
    if not isinstance(data, list):
        raise ExtractionParseError(f"stage 2: expected a list of pairs, got {data!r}")
    pairs, used = [], set()
    for item in data:
        if not (isinstance(item, list) and len(item) == 2 and all(isinstance(x, str) for x in item)):
            raise ExtractionParseError(f'stage 2: expected pairs of labels like ["1A", "2B"], got {item!r}')
        a, b = sorted(item)
        bad = [x for x in (a, b) if x not in step.candidates]
        if bad:
            raise ExtractionParseError(f"stage 2: unknown labels {bad}; valid: {', '.join(step.candidates)}")
        if not (a.startswith("1") and b.startswith("2")):
            raise ExtractionParseError(f"stage 2: a pair joins component 1 to component 2, got {item!r}")
        if a in used or b in used:
            raise ExtractionParseError(f"stage 2: label used twice in {item!r}")
        used |= {a, b}
        pairs.append((a, b))
    return pairs


@dataclass(frozen=True)
class StepPrediction:
    step: int
    counts: dict[str, tuple[int, str]]
    pairs: list[tuple[str, str]]


def run_pipeline(
    task_name: str,
    graph: AssemblyGraph,
    steps: Sequence[Step],
    client: VLMClient,
    images: Mapping[int, Sequence[Path]] | None = None,
) -> list[StepPrediction]:
    """Both stages for every step; ``images`` per step (manual page first, then component renders)."""
    out = []
    for step in steps:
        imgs = list((images or {}).get(step.index, []))
        comps = "; ".join(
            f"component {c}: {', '.join(graph.part_by_id[p].name for p in parts)}"
            for c, parts in enumerate(step.components, start=1)
        )
        prompt1 = template(1).format(step=step.index + 1, task=task_name, components=comps)
        counts = parse_stage1(client.complete(prompt1, imgs, f"{task_name}/{step.index}/stage1"), step)
        labels = {c: [k for k in step.candidates if k.startswith(c)] for c in ("1", "2")}
        prompt2 = template(2).format(
            step=step.index + 1,
            task=task_name,
            stage1=json.dumps(counts),
            labels_1=", ".join(labels["1"]),
            labels_2=", ".join(labels["2"]),
        )
        pairs = parse_stage2(client.complete(prompt2, imgs, f"{task_name}/{step.index}/stage2"), step)
        out.append(StepPrediction(step.index, counts, pairs))
    return out


def predicted_graph(
    graph: AssemblyGraph, steps: Sequence[Step], predictions: Sequence[StepPrediction]
) -> AssemblyGraph:
    """The graph with its connection edges replaced by the predicted ones (validated: an inconsistent
    prediction raises ``GraphError``). Connector kinds are taken from the catalogue by type."""
    by_type = {c.type: c.id for c in graph.connectors}
    edges: dict[tuple[str, str], list[ConnectionInstance]] = {}
    node_of = _top_nodes(graph)
    n = 0
    for pred in predictions:
        step = steps[pred.step]
        ctype = next((t for _, t in pred.counts.values()), "mortise_tenon")
        for a, b in pred.pairs:
            r1, r2 = step.candidates[a], step.candidates[b]
            n1, n2 = node_of[(step.node, r1.part)], node_of[(step.node, r2.part)]
            original = next((e.nodes for e in graph.connections if set(e.nodes) == {n1, n2}), (n1, n2))
            if original[0] != n1:
                r1, r2 = r2, r1
            n += 1
            inst = ConnectionInstance(
                f"p{n}",
                ctype,
                None if ctype == "mortise_tenon" else by_type.get(ctype),  # type: ignore[arg-type]
                r1,
                r2,
            )
            edges.setdefault(original, []).append(inst)
    new = replace(graph, connections=tuple(ConnectionEdge(k, tuple(v)) for k, v in edges.items()))
    return new.validate()


def _top_nodes(graph: AssemblyGraph) -> dict[tuple[str, str], str]:
    """``(sub-assembly, part) -> the child of the sub-assembly that contains the part``."""
    out = {}
    for asm in graph.assemblies:
        for child in graph.children[asm.id]:
            for p in graph.leaves(child):
                out[(asm.id, p)] = child
    return out
