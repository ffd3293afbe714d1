"""Training music for the style classifier: a labelled, seeded set of rendered clips.

ballet: orchestral/chamber works from the music21 corpus (no chorales), re-orchestrated.
salsa:  latin/ballroom MMA grooves (cha-cha 120-128, rumba 100-108, salsa/mambo 180-200 BPM)
        produced like records: drum kit, bass, pads, cowbell/guiro figures.
pop:    funk/disco/pop MMA grooves.
Every class gets random vocal-like and pad layers, so "dense and sung" is not one class's
signature. MIDI is rendered with fluidsynth; the soundfont is a held-out factor.

System packages: `apt-get install mma fluidsynth fluid-soundfont-gm timgm6mb-soundfont
musescore-general-soundfont` and `pip install music21`. Output: <out>/<style>/<id>.flac
with a <id>.json sidecar each (recipe, split); rebuilding skips finished clips."""

import json
import os
import shutil
import subprocess
import tempfile
import zlib

import numpy as np

from ..errors import DanceError

STYLES = ("ballet", "salsa", "pop")
RATE = 16000

SOUNDFONTS = {
    "fluidr3": "/usr/share/sounds/sf2/FluidR3_GM.sf2",
    "timgm6mb": "/usr/share/sounds/sf2/TimGM6mb.sf2",
    "musescore": "/usr/share/sounds/sf3/MuseScore_General.sf3",
}
SOUNDFONT_PACKAGES = {
    "fluidr3": "fluid-soundfont-gm",
    "timgm6mb": "timgm6mb-soundfont",
    "musescore": "musescore-general-soundfont",
}
TRAIN_SOUNDFONTS = ("fluidr3", "timgm6mb")
HELDOUT_SOUNDFONT = "musescore"

# music21 corpus works: string quartets, chamber and orchestral-ish pieces (no chorales)
BALLET_PREFIXES = (
    "beethoven/opus18", "beethoven/opus59", "beethoven/opus74", "haydn/", "mozart/k",
    "schumann_robert/opus41", "schumann_clara/polonaise", "corelli/", "cpebach/", "weber/",
    "chopin/mazurka", "handel/", "verdi/",
)

# (groove, bpm range, family)
LATIN_GROOVES = [
    ("ChaCha", (120, 128), "chacha"), ("ChaCha1", (120, 128), "chacha"),
    ("ChaChaSus", (120, 128), "chacha"), ("ChaCha1Sus", (120, 128), "chacha"),
    ("Rhumba", (100, 108), "rumba"), ("Rhumba1", (100, 108), "rumba"),
    ("Rhumba2", (100, 108), "rumba"), ("Rhumba3", (100, 108), "rumba"),
    ("RhumbaSus", (100, 108), "rumba"), ("Bolero", (100, 108), "rumba"),
    ("Salsa", (180, 200), "salsa"), ("SalsaPlus", (180, 200), "salsa"),
    ("Mambo", (180, 200), "salsa"), ("Mambo1", (180, 200), "salsa"),
    ("Son", (180, 200), "salsa"), ("SonPlus", (180, 200), "salsa"),
]
POP_GROOVES = [
    ("BoneyM", (112, 128), "disco"), ("BoneyMPlus", (112, 128), "disco"),
    ("BVFunk", (96, 116), "funk"), ("BVFunkHorns", (96, 116), "funk"),
    ("DSoulPlus", (96, 120), "funk"), ("R&B", (90, 112), "funk"),
    ("8Beat", (100, 132), "pop"), ("8Beat1", (100, 132), "pop"),
    ("SoftRock", (88, 120), "pop"), ("SoftRock1", (88, 120), "pop"),
    ("Trance", (124, 136), "disco"), ("Trance1", (124, 136), "disco"),
    ("PopBallad", (72, 96), "pop"), ("Rock128", (60, 76), "pop"),
]

PROGRESSIONS = [
    ["C", "G", "Am", "F"], ["Am", "F", "C", "G"], ["Dm7", "G7", "Cmaj7", "Cmaj7"],
    ["Cm", "Fm", "G7", "Cm"], ["Am", "Dm", "E7", "Am"], ["C", "Am", "F", "G7"],
    ["Cm", "Ab", "Eb", "Bb"], ["F", "G", "Em", "Am"], ["Am7", "D7", "Gmaj7", "Cmaj7"],
    ["C7", "F7", "C7", "G7"],
]
VOCAL_VOICES = ["VoiceOohs", "ChoirAahs", "SynthVox", "SoloVoice", "SpaceVoice"]
PAD_VOICES = ["WarmPad", "HaloPad", "SweepPad", "Strings", "SlowStrings", "SynthStrings1", "PolySynth"]
VOCAL_PROGRAMS = [52, 53, 54, 85, 91]
PAD_PROGRAMS = [88, 89, 94, 95, 48, 49, 50]

# General MIDI program palettes for re-orchestrating a 2-6 part classical score
ORCHESTRATIONS = [
    [40, 40, 41, 42, 43],  # string quartet + bass
    [48, 48, 48, 48, 48],  # string ensemble
    [73, 68, 71, 70, 42],  # wind quintet-ish
    [0, 0, 0, 0, 0],       # piano
    [40, 48, 60, 42, 43],  # small orchestra: violin, strings, horn, cello, bass
    [73, 40, 46, 42, 42],  # flute, violin, harp, cellos
    [68, 49, 49, 60, 58],  # oboe over slow strings, horn, tuba
    [6, 40, 41, 42, 42],   # harpsichord + strings (baroque)
]


def check_system(soundfonts=None):
    """Raise one DanceError naming everything the builder needs but cannot find."""
    missing = []
    if shutil.which("mma") is None:
        missing.append("mma (apt-get install mma)")
    if shutil.which("fluidsynth") is None:
        missing.append("fluidsynth (apt-get install fluidsynth)")
    for name in soundfonts or SOUNDFONTS:
        if not os.path.isfile(SOUNDFONTS[name]):
            missing.append(f"{SOUNDFONTS[name]} (apt-get install {SOUNDFONT_PACKAGES[name]})")
    try:
        import music21  # noqa: F401
    except ImportError:
        missing.append("the music21 Python package (pip install music21==10.5.0)")
    if missing:
        raise DanceError("the music set builder needs: " + "; ".join(missing))


def _group_hash(text):
    return zlib.crc32(text.encode()) % 1000


# grooves that never appear in training (the held-out pieces/grooves split); corpus
# works are held out by hash, about 1 in 6
HELDOUT_GROOVES = {"ChaCha1Sus", "Rhumba3", "SonPlus", "BoneyMPlus", "SoftRock1", "BVFunkHorns"}


def _is_heldout_group(group):
    if "/" not in group:
        return group in HELDOUT_GROOVES
    return _group_hash(group) % 6 == 0


def ballet_pieces():
    from music21 import corpus

    out = []
    for path in corpus.getPaths():
        rel = str(path).split("/corpus/", 1)[-1]
        if rel.startswith(BALLET_PREFIXES) and not rel.endswith((".rntxt", ".krn")):
            out.append(rel)
    return sorted(set(out))


def plan(per_class, heldout_per_class, seed, clip_seconds, pieces=None):
    """Deterministic list of recipes (dicts). split is 'train' (training soundfonts, training
    groups), 'heldout_group' (training soundfonts, pieces/grooves never used in 'train')
    or 'heldout_soundfont' (training groups, the held-out soundfont)."""
    rng = np.random.default_rng(seed)
    pieces = pieces if pieces is not None else ballet_pieces()
    sources = {
        "ballet": [(p, None, "classical") for p in pieces],
        "salsa": LATIN_GROOVES,
        "pop": POP_GROOVES,
    }
    recipes = []
    for style in STYLES:
        pool = sources[style]
        train_pool = [s for s in pool if not _is_heldout_group(s[0])]
        held_pool = [s for s in pool if _is_heldout_group(s[0])]
        counts = [("train", train_pool, per_class), ("heldout_group", held_pool, heldout_per_class),
                  ("heldout_soundfont", train_pool, heldout_per_class)]
        for split, source_pool, count in counts:
            if not source_pool:
                continue
            for i in range(count):
                group, bpm_range, family = source_pool[int(rng.integers(len(source_pool)))]
                sf = HELDOUT_SOUNDFONT if split == "heldout_soundfont" else TRAIN_SOUNDFONTS[i % len(TRAIN_SOUNDFONTS)]
                recipe = {
                    "id": f"{style}_{split}_{i:04d}",
                    "style": style, "split": split, "group": group, "family": family,
                    "soundfont": sf, "clip_seconds": float(clip_seconds),
                    "seed": int(rng.integers(2**31)),
                    "vocal": bool(rng.random() < 0.45), "pad": bool(rng.random() < 0.45),
                    "transpose": int(rng.integers(-5, 7)),
                    "level_db": float(rng.uniform(-26, -14)),
                    "reverb": float(rng.uniform(0.2, 0.9) if style == "ballet" else rng.uniform(0.0, 0.5)),
                }
                if style == "ballet":
                    recipe["bpm"] = float(rng.uniform(56, 150))
                    recipe["orchestration"] = int(rng.integers(len(ORCHESTRATIONS)))
                else:
                    recipe["bpm"] = float(rng.uniform(*bpm_range))
                    recipe["progression"] = int(rng.integers(len(PROGRESSIONS)))
                    # latin and pop share instrumentation (kit, comping, hand percussion
                    # at random) so that the rhythm and tempo, not the timbre of the
                    # groove library, tell them apart, as on real records
                    recipe["comp"] = bool(rng.random() < 0.6)
                    if style == "salsa":
                        recipe["kit"] = bool(rng.random() < 0.9)
                        recipe["cowbell"] = bool(rng.random() < 0.6)
                        recipe["guiro"] = bool(rng.random() < 0.6)
                    else:
                        recipe["handperc"] = bool(rng.random() < 0.3)
                recipes.append(recipe)
    return recipes


# ---------------------------------------------------------------- MMA (latin, pop)

def mma_source(recipe):
    """MMA text for one groove recipe (chord progression looped over the clip)."""
    rng = np.random.default_rng(recipe["seed"])
    bpm = recipe["bpm"]
    bars = int(np.ceil((recipe["clip_seconds"] + 3.0) * bpm / 240.0)) + 1
    prog = PROGRESSIONS[recipe["progression"]]
    # MMA humanises timing and velocity with its own random generator: seed it
    lines = [f"RndSeed {recipe['seed'] % 100000}", f"Tempo {bpm:.1f}", f"Groove {recipe['group']}",
             f"Transpose {recipe['transpose']}"]
    if recipe.get("pad"):
        lines += ["Begin Chord-Pad", f"  Voice {PAD_VOICES[int(rng.integers(len(PAD_VOICES)))]}",
                  "  Sequence { 1 1 60 }", "  Octave 5", "  Volume mp", "End"]
    if recipe.get("vocal"):
        phrases = ["1 4 90; 2 8 80; 2.5 8 80; 3 2 90", "1 2 90; 3 4 85; 4 4 80",
                   "1.5 8 85; 2 4 90; 3 8 80; 3.5 4 85", "1 1 85"]
        lines += ["Begin Aria-Vox", f"  Voice {VOCAL_VOICES[int(rng.integers(len(VOCAL_VOICES)))]}",
                  "  Sequence { " + phrases[int(rng.integers(len(phrases)))] + " }",
                  f"  Octave {int(rng.integers(5, 7))}", "  Volume f", "End"]
    if recipe.get("comp"):
        voice = ["EPiano", "RhodesPiano", "CleanGuitar", "Piano1", "Organ2", "BrassSection"][int(rng.integers(6))]
        rhythm = ["1 8 80; 2.5 8 75; 4 8 75", "1.5 8 75; 2.5 8 75; 3.5 8 75; 4.5 8 75", "1 4 80; 3 4 80"][int(rng.integers(3))]
        lines += ["Begin Chord-Comp", f"  Voice {voice}", f"  Sequence {{ {rhythm} }}", "  Octave 5", "  Volume mp", "End"]
    if recipe.get("kit"):
        # drum-kit parts of the dance's own rhythm, as ballroom records play them
        kick, snare, hat = {
            "chacha": ("1 0 100; 3 0 90", "4 0 80; 4.5 0 80", "1 0 70; 2 0 60; 3 0 70; 4 0 60"),
            "rumba": ("1 0 100; 2.5 0 70; 3 0 90", "4 0 85", "1 0 60; 1.5 0 45; 2 0 60; 2.5 0 45; 3 0 60; 3.5 0 45; 4 0 60; 4.5 0 45"),
            "salsa": ("2.5 0 80; 4 0 90", "2 0 70; 4 0 80", "1 0 70; 2 0 60; 3 0 70; 4 0 60"),
        }[recipe["family"]]
        lines += ["Begin Drum-KitKick", "  Tone KickDrum1", f"  Sequence {{ {kick} }}", "End",
                  "Begin Drum-KitSnare", f"  Tone {['SnareDrum1', 'SideKick', 'HandClap'][int(rng.integers(3))]}",
                  f"  Sequence {{ {snare} }}", "End",
                  "Begin Drum-KitHat", f"  Tone {['ClosedHiHat', 'Shaker', 'RideCymbal1'][int(rng.integers(3))]}",
                  f"  Sequence {{ {hat} }}", "End"]
    if recipe.get("cowbell"):
        lines += ["Begin Drum-XBell", "  Tone CowBell", "  Sequence { 1 0 80; 2 0 65; 3 0 80; 4 0 65 }", "End"]
    if recipe.get("guiro"):
        lines += ["Begin Drum-XGuiro", "  Tone LongGuiro", "  Sequence { 1 0 70; 2 0 60; 3 0 70; 4 0 60 }", "End"]
    if recipe.get("handperc"):  # pop records use hand percussion too
        tone = ["Tambourine", "Shaker", "LowConga", "CowBell"][int(rng.integers(4))]
        lines += ["Begin Drum-XPerc", f"  Tone {tone}", "  Sequence { 1.5 0 60; 2.5 0 60; 3.5 0 60; 4.5 0 60 }", "End"]
    for bar in range(bars):
        lines.append(f"{bar + 1} {prog[bar % len(prog)]}")
    return "\n".join(lines) + "\n"


def render_mma(recipe, workdir, timeout):
    src = os.path.join(workdir, "song.mma")
    mid = os.path.join(workdir, "song.mid")
    with open(src, "w") as f:
        f.write(mma_source(recipe))
    proc = subprocess.run(["mma", "-f", mid, src], capture_output=True, text=True, timeout=timeout)
    if proc.returncode != 0 or not os.path.isfile(mid):
        raise RuntimeError(f"mma failed for {recipe['group']}: {proc.stdout[-300:]} {proc.stderr[-300:]}")
    return mid, 240.0 / recipe["bpm"]  # skip the first bar (intro pickups)


# ---------------------------------------------------------------- music21 (ballet)

def write_midi(path, tracks, bpm, ticks=480):
    """Minimal type-1 MIDI writer. tracks: [(program, channel, [(start_q, dur_q, pitch, vel)])],
    times in quarter notes."""
    def vlq(n):
        out = [n & 0x7F]
        n >>= 7
        while n:
            out.append((n & 0x7F) | 0x80)
            n >>= 7
        return bytes(reversed(out))

    def chunk(tag, data):
        return tag + len(data).to_bytes(4, "big") + data

    tempo = int(round(60_000_000 / bpm))
    chunks = [chunk(b"MThd", (1).to_bytes(2, "big") + (len(tracks) + 1).to_bytes(2, "big") + ticks.to_bytes(2, "big"))]
    chunks.append(chunk(b"MTrk", b"\x00\xff\x51\x03" + tempo.to_bytes(3, "big") + b"\x00\xff\x2f\x00"))
    for program, channel, notes in tracks:
        events = []
        for start, dur, pitch, vel in notes:
            t0 = int(round(start * ticks))
            t1 = max(t0 + 1, int(round((start + dur) * ticks)))
            events.append((t0, 1, bytes([0x90 | channel, pitch, vel])))
            events.append((t1, 0, bytes([0x80 | channel, pitch, 0])))
        events.sort(key=lambda e: (e[0], e[1]))
        data = bytearray(b"\x00" + bytes([0xC0 | channel, program]))
        data += b"\x00" + bytes([0xB0 | channel, 91, 90])  # reverb send
        now = 0
        for t, _, msg in events:
            data += vlq(t - now) + msg
            now = t
        data += b"\x00\xff\x2f\x00"
        chunks.append(chunk(b"MTrk", bytes(data)))
    with open(path, "wb") as f:
        f.write(b"".join(chunks))


_SCORE_CACHE = {}


def _score_notes(rel):
    """Per-part note lists [(offset_q, dur_q, midi, velocity)] of a corpus work (cached)."""
    if rel not in _SCORE_CACHE:
        from music21 import corpus

        score = corpus.parse(rel)
        parts = []
        for part in score.parts:
            notes = []
            for n in part.flatten().notes:
                vel = n.volume.velocity or 80
                for p in n.pitches:
                    notes.append((float(n.offset), max(float(n.quarterLength), 0.1), int(p.midi), int(vel)))
            if notes:
                parts.append(notes)
        if len(_SCORE_CACHE) > 8:
            _SCORE_CACHE.clear()
        _SCORE_CACHE[rel] = parts
    return _SCORE_CACHE[rel]


def render_score(recipe, workdir):
    rng = np.random.default_rng(recipe["seed"])
    parts = _score_notes(recipe["group"])
    if not parts:
        raise RuntimeError(f"{recipe['group']} has no notes")
    need_q = (recipe["clip_seconds"] + 2.0) * recipe["bpm"] / 60.0
    end_q = max(n[0] + n[1] for part in parts for n in part)
    start_q = float(rng.uniform(0, max(0.0, end_q - need_q)))
    start_q = np.floor(start_q)
    palette = ORCHESTRATIONS[recipe["orchestration"]]
    tracks = []
    for i, part in enumerate(parts[:8]):
        notes = [(s - start_q, d, p, v) for s, d, p, v in part if start_q <= s < start_q + need_q]
        shift = int(np.clip(recipe["transpose"], -2, 2))  # small: keep instruments in range
        notes = [(s, d, min(120, max(24, p + shift)), min(127, max(30, int(v * rng.uniform(0.8, 1.1)))))
                 for s, d, p, v in notes]
        channel = i if i < 9 else i + 1
        tracks.append((palette[min(i, len(palette) - 1)], channel, notes))
    if recipe.get("vocal") and tracks[0][2]:
        tracks.append((VOCAL_PROGRAMS[int(rng.integers(len(VOCAL_PROGRAMS)))], 10, tracks[0][2]))
    if recipe.get("pad") and tracks[-1][2]:
        bass = [(s, max(d, 2.0), p + 12, 60) for s, d, p, v in tracks[min(len(parts), 8) - 1][2]]
        tracks.append((PAD_PROGRAMS[int(rng.integers(len(PAD_PROGRAMS)))], 11, bass))
    if not any(t[2] for t in tracks):
        raise RuntimeError(f"{recipe['group']}: empty excerpt")
    mid = os.path.join(workdir, "song.mid")
    write_midi(mid, tracks, recipe["bpm"])
    return mid, 0.0


# ---------------------------------------------------------------- rendering

def fluidsynth_render(mid, soundfont, reverb, out_wav, timeout):
    """Render with a hard time limit (some MIDI files make fluidsynth write forever)."""
    cmd = ["fluidsynth", "-ni", "-q", "-F", out_wav, "-r", str(RATE), "-g", "0.5",
           "-o", f"synth.reverb.room-size={reverb:.2f}", "-o", "synth.reverb.level=0.7",
           SOUNDFONTS[soundfont], mid]
    try:
        subprocess.run(cmd, capture_output=True, timeout=timeout, check=False)
    except subprocess.TimeoutExpired:
        raise RuntimeError(f"fluidsynth took over {timeout} s on {mid}") from None
    if not os.path.isfile(out_wav) or os.path.getsize(out_wav) < 1000:
        raise RuntimeError("fluidsynth wrote no audio")


def render_clip(recipe, timeout=60.0):
    """Render one recipe to a mono float32 clip at RATE (clip_seconds long, level-normalised)."""
    import soundfile as sf

    with tempfile.TemporaryDirectory(prefix="musicset_") as work:
        if recipe["style"] == "ballet":
            mid, skip = render_score(recipe, work)
        else:
            mid, skip = render_mma(recipe, work, timeout)
        wav = os.path.join(work, "out.wav")
        fluidsynth_render(mid, recipe["soundfont"], recipe["reverb"], wav, timeout)
        audio, rate = sf.read(wav, dtype="float32", always_2d=True)
    audio = audio.mean(axis=1)
    n = int(recipe["clip_seconds"] * RATE)
    start = int(skip * RATE)
    # start at the first sound if the excerpt begins with rests
    loud = np.flatnonzero(np.abs(audio) > 1e-3)
    if len(loud):
        start = max(start, int(loud[0]))
    clip = audio[start:start + n]
    if len(clip) < n * 0.8:
        raise RuntimeError(f"render too short ({len(clip) / RATE:.1f} s)")
    rms = float(np.sqrt(np.mean(clip ** 2)))
    if rms < 1e-4:
        raise RuntimeError("render is silent")
    clip = clip * (10 ** (recipe["level_db"] / 20) / rms)
    peak = float(np.max(np.abs(clip)))
    if peak > 0.99:
        clip = clip * (0.99 / peak)
    return clip.astype(np.float32)


def build(out_dir, per_class=100, heldout_per_class=20, seed=0, clip_seconds=20.0, timeout=60.0, log=print):
    """Render every planned clip not yet on disk. Returns (rendered, skipped, failed)."""
    import soundfile as sf

    check_system()
    recipes = plan(per_class, heldout_per_class, seed, clip_seconds)
    done = skipped = failed = 0
    # grouped by piece so each corpus work is parsed once
    order = sorted(range(len(recipes)), key=lambda i: (recipes[i]["style"], recipes[i]["group"]))
    for k, recipe in enumerate(recipes[i] for i in order):
        folder = os.path.join(out_dir, recipe["style"])
        os.makedirs(folder, exist_ok=True)
        flac = os.path.join(folder, recipe["id"] + ".flac")
        side = os.path.join(folder, recipe["id"] + ".json")
        if os.path.isfile(flac) and os.path.isfile(side):
            skipped += 1
            continue
        try:
            clip = render_clip(recipe, timeout)
        except Exception as exc:  # one bad piece or groove must not stop the whole set
            failed += 1
            log(f"[{k + 1}/{len(recipes)}] {recipe['id']} {recipe['group']}: skipped ({exc})")
            continue
        sf.write(flac, clip, RATE)
        with open(side, "w") as f:
            json.dump(recipe, f, indent=1, sort_keys=True)
        done += 1
        log(f"[{k + 1}/{len(recipes)}] {recipe['id']} {recipe['group']} {recipe['soundfont']} {recipe['bpm']:.0f} bpm")
    return done, skipped, failed


def load_index(root):
    """All rendered clips under root: list of recipe dicts with an added 'path'."""
    items = []
    for style in STYLES:
        folder = os.path.join(root, style)
        if not os.path.isdir(folder):
            continue
        for name in sorted(os.listdir(folder)):
            if name.endswith(".json"):
                with open(os.path.join(folder, name)) as f:
                    rec = json.load(f)
                rec["path"] = os.path.join(folder, name[:-5] + ".flac")
                if os.path.isfile(rec["path"]):
                    items.append(rec)
    if not items:
        raise DanceError(f"no rendered clips under {root}: build them with `python scripts/build_music_set.py --out {root}`")
    return items
