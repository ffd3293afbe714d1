"""The music wing: audio decoding, features, tempo and beats, the style classifier
(torch) and its numpy runtime, the style timeline, musicnn embeddings and the builder of
the classifier's training music set."""
