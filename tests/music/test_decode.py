import numpy as np
import pytest
from support import write_tone

from core.errors import DanceError
from core.music.decode import decode_audio


@pytest.mark.parametrize("ext,fmt", [("wav", "WAV"), ("flac", "FLAC"), ("ogg", "OGG"), ("mp3", "MP3")])
def test_formats_decode_to_mono_at_the_requested_rate(tmp_path, ext, fmt):
    path = write_tone(tmp_path / f"song.{ext}", 2.0, rate=44100, freq=440.0, channels=2, fmt=fmt)
    samples, rate = decode_audio(path, 16000)
    assert rate == 16000 and samples.dtype == np.float32 and samples.ndim == 1
    assert abs(len(samples) / 16000 - 2.0) < 0.08  # mp3 adds encoder padding
    spectrum = np.abs(np.fft.rfft(samples[4000:20000]))
    peak_hz = np.argmax(spectrum) * 16000 / 16000
    assert abs(peak_hz - 440) < 3  # the tone survives decoding and resampling


def test_resampling_filters_above_the_new_nyquist(tmp_path):
    path = write_tone(tmp_path / "high.wav", 1.0, rate=48000, freq=11000.0)
    samples, _ = decode_audio(path, 16000)  # 11 kHz is above 8 kHz: must vanish, not alias
    assert np.abs(samples[400:-400]).max() < 0.01  # (the abrupt start and end of the file click)


def test_bad_inputs(tmp_path):
    with pytest.raises(DanceError, match="not found"):
        decode_audio(tmp_path / "missing.wav")
    empty = tmp_path / "empty.wav"
    empty.write_bytes(b"")
    with pytest.raises(DanceError, match="empty"):
        decode_audio(empty)
    corrupt = tmp_path / "corrupt.mp3"
    corrupt.write_bytes(b"\x00\x01garbage" * 100)
    with pytest.raises(DanceError, match="not a readable audio file"):
        decode_audio(corrupt)
    short = write_tone(tmp_path / "short.wav", 0.2)
    with pytest.raises(DanceError, match="at least 0.5 s"):
        decode_audio(short)
