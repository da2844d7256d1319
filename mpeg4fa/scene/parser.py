"""VRML97 / BT parser: text → :class:`~mpeg4fa.scene.nodes.Scene`.

Grammar (VRML97 §A, plus BT's top-level descriptors and commands)::

    scene      := statement*
    statement  := node | 'PROTO' proto | 'EXTERNPROTO' externproto | 'ROUTE' route
                | (BT) 'InitialObjectDescriptor' {...} | 'AT' time {...} ...
    node       := 'DEF' name node | 'USE' name | Type '{' (field value | field 'IS' name | route | proto)* '}'

The parser is written as generators run by a trampoline (:func:`_run`): a nested node is a sub-generator
pushed on an explicit stack, so nesting depth is bounded only by ``Limits.max_depth`` and never by Python's
recursion limit.  Main loop steps of a node body:

1. read a field name (or ``}``, ``ROUTE``, ``PROTO``, a Script/PROTO interface declaration);
2. resolve it through the node-spec table (aliases D17) or the PROTO interface;
3. read the value by field type — bracketed numeric MF fields in bulk with numpy (lexer.bulk_numbers);
4. check bounds (D8, D10) and node data types; record ``field_pos``.
"""

from __future__ import annotations

from collections.abc import Generator
from typing import Any

import numpy as np

from ..errors import Diagnostic, LimitError, ParseError, UnsupportedError
from ..limits import Limits  # noqa: F401  (re-exported: mpeg4fa.scene.Limits)
from . import nodespec
from .lexer import WORD, Lexer, short
from ._valuereader import ValueReader
from .nodes import Node, Route, Scene, SourcePos
from . import ndt as _ndt
from .nodespec import FIELD_ALIASES, FIELD_TYPES, FieldSpec
from .protos import IsRef, ProtoDecl, ScriptInterface  # noqa: F401  (re-exported: mpeg4fa.scene.ProtoDecl, ...)
from .protos import empty_default as _empty_default, run as _run


class _Scope:
    """A DEF/PROTO namespace: the file, or one PROTO body."""

    __slots__ = ("defs", "routes", "protos", "parent", "proto")

    def __init__(self, parent: _Scope | None = None, proto: ProtoDecl | None = None) -> None:
        self.defs: dict[str, Node] = {}
        self.routes: list[Route] = []
        self.protos: dict[str, ProtoDecl] = {}
        self.parent = parent
        self.proto = proto

    def find_proto(self, name: str) -> ProtoDecl | None:
        s: _Scope | None = self
        while s is not None:
            if name in s.protos:
                return s.protos[name]
            s = s.parent
        return None


_BT_SKIP_BLOCKS = {"InitialObjectDescriptor", "ObjectDescriptor", "ObjectDescriptorUpdate", "ESDescriptor",
                   "ES_Descriptor", "IPMP_Descriptor", "AT", "RAP"}
_BT_COMMANDS = {"REPLACE", "INSERT", "DELETE", "APPEND", "UPDATE", "EXTERNPROTOUPDATE"}
_INTERFACE_WORDS = ("field", "exposedField", "eventIn", "eventOut")


class Parser(ValueReader):
    """One parse of one text.  Use :func:`mpeg4fa.scene.parse`."""

    def __init__(self, text: str, source: str, fmt: str, limits: Limits, strict_bifs: bool) -> None:
        self.lx = Lexer(text, source)
        self.source = source
        self.format = fmt
        self.limits = limits
        self.strict_bifs = strict_bifs
        self.depth = 0
        self.n_nodes = 0
        self.size: dict[int, int] = {}
        self.open: set[int] = set()
        self.diagnostics: list[Diagnostic] = []

    # -- helpers --------------------------------------------------------------------------------------------
    def sp(self, pos: int) -> SourcePos:
        line, col = self.lx.line_col(pos)
        return SourcePos(self.source, line, col)

    def err(self, msg: str, pos: int, cls: type[ParseError] = ParseError) -> ParseError:
        return self.lx.error(msg, pos, cls)

    def warn(self, msg: str, pos: int, code: str = "", severity: str = "warning") -> None:
        line, col = self.lx.line_col(pos)
        self.diagnostics.append(Diagnostic(msg, self.source, line, col, severity, code))

    def _add_size(self, node: Node, pos: int, extra: int = 0) -> None:
        total = 1 + extra
        size = self.size
        for child in node.children():
            total += size.get(id(child), 1)
        size[id(node)] = total
        if total > self.limits.max_expanded_nodes:
            raise self.err(f"expanded scene exceeds max_expanded_nodes={self.limits.max_expanded_nodes} "
                           f"(this {node.type} expands to {total} nodes through USE/PROTO instancing)",
                           pos, LimitError)

    # -- top level ------------------------------------------------------------------------------------------
    def parse(self) -> Scene:
        lx = self.lx
        text = lx.text
        if len(text) > self.limits.max_bytes:
            raise self.err(f"input has {len(text)} characters, more than max_bytes={self.limits.max_bytes}",
                           0, LimitError)
        if text.startswith("\ufeff"):
            lx.pos = 1
        head = text[lx.pos:lx.pos + 200].split("\n", 1)[0]
        if head.startswith("#VRML"):
            if not head.startswith("#VRML V2.0 utf8"):
                raise UnsupportedError(f"{self.source}:1:1: unsupported header {head.strip()[:60]!r}: only "
                                       "VRML97 '#VRML V2.0 utf8' text is read (D9)")
            fmt = "vrml"
        elif text.lstrip("\ufeff \t\n").startswith("<"):
            raise UnsupportedError(f"{self.source}: XMT/XML scenes are not supported; convert them to BT or "
                                   "VRML97 (D9)")
        else:
            fmt = "bt"
        if self.format != "auto":
            fmt = self.format
        self.format = fmt
        top = _Scope()
        roots: list[Node] = _run(self._g_statements(top, [], None, toplevel=True))
        total = 0
        for r in roots:
            total += self.size.get(id(r), 1)
            if total > self.limits.max_expanded_nodes:
                raise self.err(f"expanded scene exceeds max_expanded_nodes={self.limits.max_expanded_nodes} "
                               f"({total} nodes through USE/PROTO instancing)", self._offset(r.pos), LimitError)
        return Scene(roots=roots, source=self.source, format=fmt, defs=top.defs, routes=top.routes,
                     protos=top.protos, diagnostics=self.diagnostics)

    def _offset(self, pos: SourcePos | None) -> int:
        """Character offset of a SourcePos (for errors raised after parsing)."""
        if pos is None:
            return 0
        text = self.lx.text
        off = 0
        for _ in range(pos.line - 1):
            off = text.find("\n", off) + 1
        return off + pos.col - 1

    def _g_statements(self, scope: _Scope, out: list[Node], end: str | None,
                      toplevel: bool = False) -> Generator[Any, Any, Any]:
        """Statements until ``end`` (']' or '}') or end of file (``end`` None)."""
        lx = self.lx
        text = lx.text
        while True:
            p = lx.skip()
            if p >= lx.n:
                if end is not None:
                    raise self.err(f"unexpected end of file: expected {end!r}", p)
                return out
            ch = text[p]
            if end is not None and ch == end:
                lx.pos = p + 1
                return out
            if ch in "{}[]":
                raise self.err(f"expected a node, PROTO or ROUTE, found {ch!r}", p)
            word, wp = lx.word("a node, PROTO or ROUTE")
            if word == "PROTO":
                yield self._g_proto(scope, wp)
            elif word == "EXTERNPROTO":
                self._externproto(scope, wp)
            elif word == "ROUTE":
                self._route(scope, wp)
            elif toplevel and self.format == "bt" and word in _BT_SKIP_BLOCKS:
                self._skip_bt_block(word, wp)
            elif toplevel and self.format == "bt" and word in _BT_COMMANDS:
                raise self.err(f"unsupported BT command {short(word)!r} outside a scene (only the scene graph "
                               "and descriptor blocks are read)", wp)
            else:
                lx.pos = wp
                node = yield self._g_node(scope, allow_null=False)
                out.append(node)

    def _skip_bt_block(self, word: str, wp: int) -> None:
        """Skip a BT descriptor/command block ``Word [args] { ... }`` (balanced braces, strings respected)."""
        lx = self.lx
        text = lx.text
        head_end = text.find("{", lx.pos)
        args = text[lx.pos:head_end].strip() if head_end >= 0 else ""
        if head_end < 0 or len(args) > 200 or any(c in args for c in '}[]"#'):
            raise self.err(f"expected '{{' after BT {word}", lx.skip())
        lx.pos = head_end + 1
        depth = 1
        while depth:
            p = lx.skip()
            if p >= lx.n:
                raise self.err(f"unexpected end of file inside the BT {word} block that starts here", wp)
            ch = text[p]
            if ch == '"':
                lx.string("a string")
                continue
            if ch == "{":
                depth += 1
            elif ch == "}":
                depth -= 1
            m = WORD.match(text, p)
            lx.pos = m.end() if m else p + 1
        if word in ("AT", "RAP"):
            self.warn(f"BT command block '{word} {args}' skipped: scene updates are not applied", wp,
                      "bt-command")
        else:
            self.warn(f"BT {word} skipped (object descriptors are not part of the scene graph)", wp,
                      "bt-descriptor", "info")

    # -- ROUTE / PROTO -----------------------------------------------------------------------------------
    def _route(self, scope: _Scope, wp: int) -> None:
        lx = self.lx
        src, sp_ = lx.word("'node.eventOut' after ROUTE")
        to, tp = lx.word("TO")
        if to != "TO":
            raise self.err(f"expected TO in ROUTE, found {short(to)!r}", tp)
        dst, dp = lx.word("'node.eventIn' after TO")
        parts = []
        types = []
        for ref, rp, kind in ((src, sp_, "eventOut"), (dst, dp, "eventIn")):
            if ref.count(".") != 1 or not all(ref.split(".")):
                raise self.err(f"expected 'node.{kind}' in ROUTE, found {short(ref)!r}", rp)
            name, fld = ref.split(".")
            node = scope.defs.get(name)
            if node is None:
                raise self.err(f"ROUTE refers to undefined node {short(name)!r} (no DEF before it)", rp)
            ftype = _event_type(node, fld, kind)
            if ftype is None:
                raise self.err(f"ROUTE: {node.type} {short(name)!r} has no {kind} {short(fld)!r}", rp)
            parts += [name, fld]
            types.append(ftype)
        if types[0] != types[1]:
            raise self.err(f"ROUTE connects {types[0]} {src} to {types[1]} {dst}: the types must be equal", dp)
        scope.routes.append(Route(parts[0], parts[1], parts[2], parts[3], self.sp(wp)))

    def _interface_decl(self, allow_default: bool, decl_scope: _Scope | None) -> Generator[Any, Any, Any]:
        """One ``access type name [default]`` declaration → FieldSpec (generator: defaults may hold nodes)."""
        lx = self.lx
        access, ap = lx.word("field, exposedField, eventIn or eventOut")
        if access not in _INTERFACE_WORDS:
            raise self.err(f"expected field, exposedField, eventIn or eventOut, found {short(access)!r}", ap)
        ftype, tp = lx.word("a field type")
        if ftype not in FIELD_TYPES:
            raise self.err(f"unknown field type {short(ftype)!r}", tp)
        name, _ = lx.ident("a field name")
        default: Any = _empty_default(ftype)
        if allow_default and access in ("field", "exposedField"):
            spec = FieldSpec(name, ftype, default, access)
            default = yield self._g_value(spec, f"{name} ({ftype})", decl_scope or _Scope(), None)
        return FieldSpec(name, ftype, default, access)

    def _g_proto(self, scope: _Scope, wp: int) -> Generator[Any, Any, Any]:
        lx = self.lx
        name, np_ = lx.ident("a PROTO name")
        if name in nodespec.NODE_SPECS:
            raise self.err(f"PROTO {short(name)!r} redefines a built-in node type", np_)
        lx.expect("[", "'[' to open the PROTO interface")
        fields: dict[str, FieldSpec] = {}
        while lx.peek() != "]":
            if lx.pos >= lx.n:
                raise self.err("unexpected end of file in PROTO interface: expected ']'", lx.pos)
            fp = lx.pos
            spec = yield self._interface_decl(True, scope)
            if spec.name in fields:
                raise self.err(f"PROTO {name}: field {spec.name!r} declared twice", fp)
            fields[spec.name] = spec
        lx.pos += 1
        decl = ProtoDecl(name, fields, pos=self.sp(wp))
        body_scope = _Scope(scope, decl)
        lx.expect("{", "'{' to open the PROTO body")
        yield self._g_statements(body_scope, decl.body, "}")
        if not decl.body:
            raise self.err(f"PROTO {name} has an empty body (it needs at least one node)", wp)
        decl.routes, decl.protos, decl.defs = body_scope.routes, body_scope.protos, body_scope.defs
        size = sum(self.size.get(id(n), 1) for n in decl.body)
        self.size[id(decl)] = size
        scope.protos[name] = decl
        return decl

    def _externproto(self, scope: _Scope, wp: int) -> None:
        lx = self.lx
        name, np_ = lx.ident("an EXTERNPROTO name")
        if name in nodespec.NODE_SPECS:
            raise self.err(f"EXTERNPROTO {short(name)!r} redefines a built-in node type", np_)
        lx.expect("[", "'[' to open the EXTERNPROTO interface")
        fields: dict[str, FieldSpec] = {}
        while lx.peek() != "]":
            if lx.pos >= lx.n:
                raise self.err("unexpected end of file in EXTERNPROTO interface: expected ']'", lx.pos)
            fp = lx.pos
            spec = _run(self._interface_decl(False, None))
            if spec.name in fields:
                raise self.err(f"EXTERNPROTO {name}: field {spec.name!r} declared twice", fp)
            fields[spec.name] = spec
        lx.pos += 1
        urls = self._mfstring("EXTERNPROTO url (MFString)")
        scope.protos[name] = ProtoDecl(name, fields, external=True, urls=urls, pos=self.sp(wp))
        self.size[id(scope.protos[name])] = 1

    # -- nodes ----------------------------------------------------------------------------------------------
    def _g_node(self, scope: _Scope, allow_null: bool) -> Generator[Any, Any, Any]:
        lx = self.lx
        word, wp = lx.word("a node")
        if word == "NULL":
            if not allow_null:
                raise self.err("NULL is not allowed here (expected a node)", wp)
            return None
        if word == "USE":
            name, np_ = lx.def_name("a DEF name after USE")
            node = scope.defs.get(name)
            if node is None:
                raise self.err(f"USE of undefined name {short(name)!r} (no DEF before it)", np_)
            if id(node) in self.open:
                raise self.err(f"USE {short(name)!r} inside its own DEF: a cycle", np_)
            return node
        def_name = None
        if word == "DEF":
            def_name, _ = lx.def_name("a name after DEF")
            word, wp = lx.word("a node type after DEF " + def_name)
        if word in ("PROTO", "EXTERNPROTO", "ROUTE", "DEF", "USE", "IS", "TO", "NULL"):
            raise self.err(f"expected a node type, found keyword {short(word)!r}", wp)
        proto = scope.find_proto(word)
        if proto is None and word not in nodespec.NODE_SPECS:
            raise self.err(f"unknown node type {short(word)!r}", wp)
        self.n_nodes += 1
        if self.n_nodes > self.limits.max_nodes:
            raise self.err(f"more than max_nodes={self.limits.max_nodes} nodes", wp, LimitError)
        self.depth += 1
        if self.depth > self.limits.max_depth:
            raise self.err(f"nodes nested deeper than max_depth={self.limits.max_depth}", wp, LimitError)
        node = Node(word, def_name=def_name, pos=self.sp(wp), proto=proto)
        node.src = lx.src
        if def_name is not None:
            scope.defs[def_name] = node
        self.open.add(id(node))
        lx.expect("{", f"'{{' after {word}")
        yield self._g_body(node, scope, wp)
        self.open.discard(id(node))
        self.depth -= 1
        extra = self.size.get(id(proto), 0) if proto is not None else 0
        self._add_size(node, wp, extra)
        return node

    def _resolve_field(self, node: Node, name: str, np_: int) -> FieldSpec:
        iface = node.proto.fields if node.proto is not None else nodespec.NODE_SPECS[node.type]
        spec = iface.get(name)
        if spec is not None:
            return spec
        alias = FIELD_ALIASES.get(node.type, {}).get(name)
        if alias is not None and node.proto is None:
            if self.strict_bifs:
                raise self.err(f"unknown {node.type} field {short(name)!r} (BIFS name: {alias})", np_)
            return iface[alias]
        raise self.err(f"unknown field {short(name)!r} in {node.type}", np_)

    def _g_body(self, node: Node, scope: _Scope, wp: int) -> Generator[Any, Any, Any]:
        lx = self.lx
        text = lx.text
        while True:
            p = lx.skip()
            if p >= lx.n:
                line, col = lx.line_col(wp)
                raise self.err(f"unexpected end of file: expected '}}' to close {node.type} opened at "
                               f"{line}:{col}", p)
            if text[p] == "}":
                lx.pos = p + 1
                return node
            name, np_ = lx.word(f"a field name or '}}' in {node.type}")
            if name == "ROUTE":
                self._route(scope, np_)
                continue
            if name in ("PROTO", "EXTERNPROTO"):
                if name == "PROTO":
                    yield self._g_proto(scope, np_)
                else:
                    self._externproto(scope, np_)
                continue
            if name in _INTERFACE_WORDS and node.type == "Script" and not isinstance(node.proto, ProtoDecl):
                lx.pos = np_
                spec = yield self._interface_decl(False, scope)
                if node.proto is None:
                    node.proto = ScriptInterface(dict(nodespec.NODE_SPECS["Script"]))
                if spec.name in node.proto.fields:
                    raise self.err(f"Script field {spec.name!r} declared twice", np_)
                node.proto.fields[spec.name] = spec
                vp = lx.skip()
                if _peek_word(lx) == "IS":
                    lx.word("IS")
                    self._is(node, spec, scope, vp)
                elif spec.has_value:
                    node.field_pos[spec.name] = self.sp(vp)
                    value = yield self._g_value(spec, f"{spec.name} ({spec.type})", scope, node)
                    node.fields[spec.name] = value
                continue
            spec = self._resolve_field(node, name, np_)
            canon = spec.name
            if canon in node.fields:
                raise self.err(f"field {canon!r} of {node.type} given twice", np_)
            vp = lx.skip()
            if _peek_word(lx) == "IS":
                lx.word("IS")
                self._is(node, spec, scope, vp)
                continue
            if not spec.has_value:
                raise self.err(f"{spec.access} {canon!r} of {node.type} cannot be given a value", np_)
            node.field_pos[canon] = self.sp(vp)
            value = yield self._g_value(spec, f"{canon} ({spec.type})", scope, node)
            node.fields[canon] = value
            if spec.bounds is not None:
                self._check_bounds(node, spec, value, vp)

    def _is(self, node: Node, spec: FieldSpec, scope: _Scope, vp: int) -> None:
        lx = self.lx
        target, tp = lx.ident("a PROTO field name after IS")
        decl = scope.proto
        if decl is None:
            raise self.err("IS is only allowed inside a PROTO body", vp)
        ispec = decl.fields.get(target)
        if ispec is None:
            raise self.err(f"IS {short(target)!r}: PROTO {decl.name} has no such field", tp)
        if ispec.type != spec.type:
            raise self.err(f"IS {short(target)!r}: PROTO field is {ispec.type}, {node.type}.{spec.name} is "
                           f"{spec.type}", tp)
        node.fields[spec.name] = IsRef(target, self.sp(tp))
        node.field_pos[spec.name] = self.sp(vp)
        if spec.type in ("SFNode", "MFNode"):
            self._bind(decl, target, node, spec, tp)

    def _bind(self, decl: ProtoDecl, target: str, node: Node, spec: FieldSpec, tp: int) -> None:
        """Record where PROTO field ``target`` reaches through IS and check its default there (D18, #29)."""
        if node.proto is None:
            new = [(node.type, spec.name)]
        elif isinstance(node.proto, ProtoDecl):
            new = list(node.proto.bindings.get(spec.name, []))
        else:  # a Script's own field: untyped
            return
        known = decl.bindings.setdefault(target, [])
        new = [b for b in new if b not in known]
        known.extend(new)
        default = decl.fields[target].default
        for child in default if isinstance(default, list) else [default]:
            if isinstance(child, Node):
                off = self._offset(child.pos) if child.pos is not None else tp
                for owner, fname in new:
                    self._check_one(owner, fname, child, off, f" (default of PROTO {decl.name} field {target})")

    def _check_bounds(self, node: Node, spec: FieldSpec, value: Any, vp: int) -> None:
        lo, hi = spec.bounds  # type: ignore[misc]
        if isinstance(value, np.ndarray):
            bad = np.flatnonzero((value < lo) | (value > hi))
            if bad.size:
                i = int(bad[0])
                raise self.err(f"{spec.name} item {i + 1} = {int(value[i])} is outside {lo}..{hi}", vp)
        elif isinstance(value, int) and not lo <= value <= hi:
            raise self.err(f"{spec.name} {value} is outside {lo}..{hi}", vp)

    # -- values -------------------------------------------------------------------------------------------
    def _g_value(self, spec: FieldSpec, what: str, scope: _Scope, parent: Node | None) -> Generator[Any, Any, Any]:
        ftype = spec.type
        lx = self.lx
        if ftype == "SFNode":
            p = lx.skip()
            child = yield self._g_node(scope, allow_null=True)
            if child is not None:
                self._check_ndt(spec, child, p, parent)
            return child
        if ftype == "MFNode":
            p = lx.skip()
            items: list[Node] = []
            if lx.peek() == "[":
                lx.pos += 1
                while True:
                    q = lx.skip()
                    if q < lx.n and lx.text[q] == "]":
                        lx.pos = q + 1
                        break
                    if q >= lx.n:
                        line, col = lx.line_col(p)
                        raise self.err(f"unexpected end of file: expected ']' to close {what} opened at "
                                       f"{line}:{col}", q)
                    if lx.text[q] in "{}[":
                        raise self.err(f"expected a node or ']' ({what}), found {lx.text[q]!r}", q)
                    child = yield self._g_node(scope, allow_null=False)
                    self._check_ndt(spec, child, q, parent)
                    items.append(child)
            else:
                child = yield self._g_node(scope, allow_null=False)
                self._check_ndt(spec, child, p, parent)
                items.append(child)
            return items
        return self._plain_value(ftype, what)

    def _check_ndt(self, spec: FieldSpec, child: Node, pos: int, parent: Node | None) -> None:
        """Node data types (D18, issue #29): a built-in field checks its own NDT; a PROTO instance's field
        checks every built-in field its value reaches through IS."""
        if parent is None:
            return
        if parent.proto is None:
            self._check_one(parent.type, spec.name, child, pos)
        elif isinstance(parent.proto, ProtoDecl):
            for owner, fname in parent.proto.bindings.get(spec.name, ()):
                self._check_one(owner, fname, child, pos, f" (through IS {spec.name} of PROTO {parent.type})")

    def _check_one(self, owner: str, fname: str, child: Node, pos: int, via: str = "") -> None:
        got = child.type
        if isinstance(child.proto, ProtoDecl):
            base = child.proto.base_type()
            if base is None:
                return  # EXTERNPROTO: trust the author
            got = base
        verdict = _ndt.check(owner, fname, got)
        if verdict is None:
            return
        severity, msg = verdict
        if got != child.type:
            msg = msg.replace(f"found {got}", f"found {child.type} (a {got})") if severity == "error" else \
                f"{child.type} (a {got}) " + msg[len(got) + 1:]
        msg += via
        if severity == "error" or self.strict_bifs:
            raise self.err(msg, pos)
        self.warn(msg, pos, _ndt.CODE)

def _peek_word(lx: Lexer) -> str:
    m = WORD.match(lx.text, lx.skip())
    return m.group() if m else ""


def _event_type(node: Node, name: str, kind: str) -> str | None:
    """Field type of ``node``'s event ``name`` of ``kind`` (eventIn/eventOut), with the exposedField names
    ``set_x`` / ``x_changed`` of VRML97 §4.7; None if there is no such event."""
    if node.proto is not None:
        iface = node.proto.fields
    else:
        iface = nodespec.NODE_SPECS.get(node.type, {})
    spec = iface.get(name)
    if spec is not None:
        return spec.type if spec.access in (kind, "exposedField") else None
    if kind == "eventIn" and name.startswith("set_"):
        spec = iface.get(name[4:])
    elif kind == "eventOut" and name.endswith("_changed"):
        spec = iface.get(name[:-8])
    return spec.type if spec is not None and spec.access == "exposedField" else None
