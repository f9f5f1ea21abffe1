"""English instructions: a grammar per task, held-out splits, and sentence encoders (an optional extra).

``make_task(name, instruction_set="english", seed=0)`` gives a task whose
instructions are English sentences:

- :mod:`goalmap.language.grammar` describes each instruction several ways,
  with the colours, labels and places the arena figures show
  (:mod:`goalmap.language.places`), in four splits that share no sentence:
  ``"train"``, ``"paraphrase"`` (new sentence frames), ``"new-words"``
  (held-out synonyms, :mod:`goalmap.language.lexicon`) and, for trajectory
  tasks, ``"composition"`` (waypoint-target pairs never trained on);
- :mod:`goalmap.language.encoders` turns sentences into codes, offline:
  MiniLM (``all-MiniLM-L6-v2``, 384-D, the default) or WordLlama (256-D);
  both need the ``[language]`` extra (``pip install -e '.[language]'`` in a clone);
- :mod:`goalmap.language.projection` (ours) maps an embedding onto the
  directions that tell the training instructions apart (shrunk linear
  discriminant analysis, fitted on the training sentences only): the
  codes ``Dist_phi`` is trained on, by default;
- :mod:`goalmap.language.sentences` makes the task's codes and labels
  demonstrations with sentences for the follower.

Only the encoders need the extra: the grammar is plain Python.
"""

from goalmap.language.encoders import (
    ENCODERS,
    EXTRA_HINT,
    MiniLMEncoder,
    SentenceEncoder,
    WordLlamaEncoder,
    encode_cached,
    load_encoder,
)
from goalmap.language.grammar import SPLITS, Grammar, SplitSizes, sentence_splits
from goalmap.language.lexicon import NEW_WORDS, TRAIN, held_out_words, words
from goalmap.language.places import color_names, relations, target_colors
from goalmap.language.projection import MODES, InstructionProjection, ledoit_wolf_shrinkage
from goalmap.language.sentences import (
    PROJECTIONS,
    EnglishInstructions,
    TaskLanguage,
    encode_sentences,
    label_demos,
    split_codes,
)

__all__ = [
    "ENCODERS", "EXTRA_HINT", "MODES", "NEW_WORDS", "PROJECTIONS", "SPLITS", "TRAIN", "EnglishInstructions", "Grammar",
    "InstructionProjection", "MiniLMEncoder", "SentenceEncoder", "SplitSizes", "TaskLanguage", "WordLlamaEncoder",
    "color_names", "encode_cached", "encode_sentences", "held_out_words", "label_demos", "ledoit_wolf_shrinkage",
    "load_encoder", "relations", "sentence_splits", "split_codes", "target_colors", "words",
]
