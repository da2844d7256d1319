"""Live talking heads (issue 26): ``mpeg4fa serve`` streams FAP frames (with the morph weights of the page's
face and the sound) over a WebSocket to the web player's live mode, from .fap/.fba files, from text typed in
the page (espeak-ng + coarticulation + visual prosody), and from channels fed by a receiver such as PFAP RTP.
See docs/live.md.

Public API::

    LiveFace(model=None, max_targets=64)         the page's GLB and FAP frames -> morph weights
    build_server(model, streams, audio, ...) -> LiveServer      (await server.run(host, port, duration))
    QueueSource(name)                            a channel fed from a receiver thread: put(piece), close()
    PfapSource(receiver, name="pfap")            a channel from a PFAP RTP receiver's aframes()
"""

from __future__ import annotations

from .face import HeldDecoder, LiveFace, training_stream
from .server import LiveServer, Stats, build_server, serve_receiver
from .sources import FileTimeline, PfapSource, PieceSource, QueueSource, Speaker, split_sentences

__all__ = ["HeldDecoder", "LiveFace", "training_stream", "LiveServer", "Stats", "build_server", "serve_receiver", "FileTimeline",
           "PfapSource", "PieceSource", "QueueSource", "Speaker", "split_sentences"]
