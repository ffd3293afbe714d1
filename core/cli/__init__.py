"""`python -m core`: the entry (`main`) and one module per command. Nothing in core's
other wings or in the add-on imports from here."""
