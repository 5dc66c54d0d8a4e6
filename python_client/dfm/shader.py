"""The shader panel (thesis §5.2.4): the generated fragment shader and custom shaders."""

from dataclasses import dataclass, field
from typing import List

from dfm.errors import FailedPrecondition


@dataclass
class ShaderInfo:
    """GetShader: ``generated_source`` (the fragment shader generated for the current
    scene), ``custom_source`` (the custom shader serving, or ""), ``custom_active``,
    ``custom_allowed`` (the server runs with ``--allow-custom-shaders``),
    ``topology_revision``, ``program_generation``, ``frame_budget_ms`` and ``loop_cap``
    (the bounds a custom shader runs under)."""
    generated_source: str
    custom_source: str
    custom_active: bool
    custom_allowed: bool
    topology_revision: int
    program_generation: int
    frame_budget_ms: float
    loop_cap: int

    @classmethod
    def from_proto(cls, msg) -> "ShaderInfo":
        return cls(msg.generated_source, msg.custom_source, msg.custom_active,
                   msg.custom_allowed, msg.topology_revision, msg.program_generation,
                   msg.frame_budget_ms, msg.loop_cap)


@dataclass
class ShaderDiagnostic:
    """One compiler message: ``line`` (1-based in the submitted source; 0 = unknown),
    ``column`` (0 = unknown), ``severity`` ("error" or "warning"), ``message``."""
    line: int
    column: int
    severity: str
    message: str

    def __str__(self) -> str:
        where = f"line {self.line}" + (f":{self.column}" if self.column else "")
        return f"{where}: {self.severity}: {self.message}" if self.line else \
            f"{self.severity}: {self.message}"


class ShaderCompileError(FailedPrecondition):
    """A custom shader that did not compile. ``diagnostics`` lists the compiler's
    messages by line; ``log`` is the raw log. The previous shader keeps serving."""

    def __init__(self, diagnostics: List[ShaderDiagnostic], log: str):
        import grpc
        self.diagnostics = diagnostics
        self.log = log
        text = "; ".join(str(d) for d in diagnostics if d.severity == "error") or log
        super().__init__(grpc.StatusCode.FAILED_PRECONDITION,
                         "custom shader did not compile: " + text)


@dataclass
class CustomShaderResult:
    """SetCustomShader that compiled: its ``diagnostics`` (warnings) and the new
    :class:`ShaderInfo` (``shader``)."""
    diagnostics: List[ShaderDiagnostic] = field(default_factory=list)
    shader: ShaderInfo = None


def diagnostics_from_proto(msg) -> List[ShaderDiagnostic]:
    return [ShaderDiagnostic(d.line, d.column, d.severity, d.message) for d in msg.diagnostics]
