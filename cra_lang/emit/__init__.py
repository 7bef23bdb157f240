"""Emitters: IR and Machine -> text formats (spec text, JSON, Graphviz DOT)."""
