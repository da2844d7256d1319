"""Visual prosody: the head nods, the brows rise and the eyes blink with the speech (Cosatto, Ostermann,
Graf, Schroeter, "Lifelike Talking Faces for Interactive Services", Proc. IEEE 2003, §V, Fig. 2).

::

    >>> from mpeg4fa.prosody import from_timings, generate, apply_prosody
    >>> ev = from_timings(timings)                 # Prosody: accent / boundary / question_end / pause events
    >>> layer, plan = generate(ev, fps=25)         # FapStream of FAPs 19–26, 31–38, 48–50 alone
    >>> apply_prosody(lipsync_stream, ev)          # the same layer added to a lip-sync stream

- events (:mod:`.events`): :class:`Prosody`, :class:`Event`, JSON :func:`read_events` / :func:`write_events`;
- analysers: :func:`from_timings` (phoneme timings), :func:`from_speech` (espeak-ng: stress marks,
  punctuation), :func:`from_audio` (F0 peaks and energy with praat-parselmouth);
- the generator (:mod:`.generator`) driven by a personality (:func:`load_personality`,
  ``facedefs/prosody/default.toml``: the paper's Table 2 speaker), seeded.
"""

from __future__ import annotations

from .events import EVENT_TYPES, Event, Prosody, format_events, parse_events, read_events, write_events
from .extract import from_phones, from_speech, from_timings, utterance_prosody
from .generator import LAYER_FAPS, Movement, Plan, generate, plan, render
from .layer import apply_prosody, prosody_personality
from .personality import Dist, Personality, load_personality, parse_personality, personality_names


def from_audio(*args, **kwargs):
    """See :func:`mpeg4fa.prosody.audio.from_audio` (imported lazily: it loads parselmouth)."""
    from .audio import from_audio as _f

    return _f(*args, **kwargs)


__all__ = ["Event", "Prosody", "EVENT_TYPES", "read_events", "write_events", "parse_events", "format_events",
           "from_phones", "from_timings", "utterance_prosody", "from_speech", "from_audio", "plan", "render", "generate", "Plan",
           "Movement", "LAYER_FAPS", "apply_prosody", "prosody_personality", "load_personality",
           "parse_personality", "personality_names", "Personality", "Dist"]
