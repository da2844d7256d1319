"""The binary FBA bitstream of ISO/IEC 14496-2 (the face object): decode and encode FAP streams as MPEG-4
codes them (MPEG4-FBA.md §7, DECISIONS.md D15).

- :func:`read_fba` (path, bytes or binary file) -> :class:`~mpeg4fa.fap.FapStream`, :func:`iter_fba` in
  bounded memory; options ``alphabet_defaults`` (``"per_intra"`` | ``"once"``) and ``legacy_start_codes``
  (``"accept"`` | ``"refuse"``), ``range_check`` (D10);
- :func:`write_fba` / :func:`encode_fba`: predictive coding with intra planes, per-FAP quantiser steps scaled
  by ``quant``, new bounds when needed, start-code emulation prevention, the end code; the reconstructed
  stream is returned (and written as .fap with ``reconstructed=``), and ``read_fba`` gives exactly it;
- :func:`is_fba`: recognise a bitstream by its start code (not by its suffix);
- :class:`FbaInfo`: planes, intra planes, quantisers, bit rate (``info=`` of the readers).

Errors: :class:`BitstreamError` (a ParseError shown as ``file:@OFFSET``) and :class:`BitstreamUnsupported`
(DCT coding, BAP planes).
"""

from __future__ import annotations

from .bits import BitstreamError, BitstreamUnsupported
from .reader import FbaInfo, is_fba, iter_fba, read_fba
from .writer import encode_fba, write_fba

__all__ = ["read_fba", "iter_fba", "write_fba", "encode_fba", "is_fba", "FbaInfo", "BitstreamError",
           "BitstreamUnsupported"]
