"""PFAP: phonemes and facial animation parameters over RTP (Cosatto, Ostermann, Graf, Schroeter, "Lifelike
Talking Faces for Interactive Services", Proc. IEEE 2003, §V-E, Fig. 25), as specified in docs/pfap.md.

- :mod:`.packet`: the bit-exact packet codec (:func:`encode` / :func:`decode`, :class:`PfapError`) and the
  phoneme mapping table :data:`PHONEMES`;
- :mod:`.session`: :class:`Script` (what is sent), :func:`packetize` (windows, recovery), :class:`Timeline`
  (the receiver's reassembly, loss recovery, the expression state);
- :mod:`.sources`: :func:`script_from_text` (espeak-ng, emoticons, visual prosody) and
  :func:`script_from_stream` (.fap / .fba);
- :mod:`.render`: the receiver's coarticulation and FAP curves -> :class:`FapFrame` / FapStream;
- :mod:`.net`: :func:`send_packets` (paced UDP) and :class:`PfapReceiver` (live frames, sync or asyncio).
"""

from __future__ import annotations

from .net import DEFAULT_DELAY, DEFAULT_LEAD, PfapReceiver, SendReport, parse_address, send_packets
from .packet import (PHONEMES, FapDesc, Packet, PfapError, PhonemeDesc, RecoveredFap, RtpHeader, decode,
                     encode)
from .render import FapFrame, render, to_stream
from .session import FapEvent, PhonemeEvent, Script, Timeline, packetize
from .sources import script_from_stream, script_from_text

__all__ = ["PHONEMES", "FapDesc", "Packet", "PfapError", "PhonemeDesc", "RecoveredFap", "RtpHeader", "decode",
           "encode", "FapEvent", "PhonemeEvent", "Script", "Timeline", "packetize", "script_from_text",
           "script_from_stream", "FapFrame", "render", "to_stream", "PfapReceiver", "send_packets", "SendReport",
           "parse_address", "DEFAULT_DELAY", "DEFAULT_LEAD"]
