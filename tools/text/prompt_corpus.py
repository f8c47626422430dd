"""Test prompts in the style of the EmbodiedScan grounding annotations ("find the chair that is
closest to the table"), with the text the tokenizer must also survive: accents, CJK, emoji,
combining marks, whitespace runs, contractions, digits, punctuation, over-long text and
invalid UTF-8. Deterministic for a given seed.
"""
import random

OBJECTS = ["chair", "table", "door", "sofa", "couch", "bed", "lamp", "cabinet", "shelf", "window",
           "pillow", "desk", "monitor", "trash can", "refrigerator", "sink", "toilet", "picture",
           "curtain", "backpack", "box", "book", "plant", "stool", "washing machine", "tv",
           "kitchen island", "nightstand", "radiator", "towel"]
ATTRIBUTES = ["", "red", "wooden", "small", "large", "white", "black", "round", "tall", "blue",
              "leather", "metal", "striped", "empty", "open", "closed", "second", "old"]
RELATIONS = ["closest to", "farthest from", "above", "below", "on", "under", "in front of",
             "behind", "left of", "right of", "next to", "beside", "near", "across from",
             "on top of", "facing", "between", "inside", "against", "to the left of",
             "to the right of", "leftmost of", "rightmost of"]
TEMPLATES = [
    "find the {a} {o} that is {r} the {o2}",
    "the {o} {r} the {o2}",
    "select the {a} {o} {r} the {o2}",
    "there is a {a} {o} {r} the {o2}",
    "find the {o} that is between the {o2} and the {o3}",
    "choose the {o} which is {r} the {a} {o2}",
    "It's the {o} that's {r} the {o2}, isn't it?",
    "Find The {o} {r} The {o2}.",
    "FIND THE {o} {r} THE {o2}!",
    "the {o} we'll use is {r} the {o2}; they're {r} the {o3}",
    "I'd like the {o} you've put {r} the {o2}, I'm sure",
    "find the {n}th {o} from the {o2}",
    "the {o} {n} m {r} the {o2}",
    "look at the {o} ({a}) {r} the {o2}...",
]
NON_ASCII = [
    "find the café chair near the naïve door", "the Müller's stühl next to the Tür",
    "找到离门最近的椅子", "ドアの近くの椅子を見つけて", "문 옆의 의자를 찾아", "стул рядом с дверью",
    "الكرسي بجانب الباب", "दरवाज़े के पास की कुर्सी", "the 🪑 next to the 🚪", "the chair 👉🏽 here",
    "family 👨‍👩‍👧 photo above the sofa", "e\u0301 combining accent on the table",
    "the chair\u00a0near the\u3000door", "ＦＵＬＬＷＩＤＴＨ chair", "Ω ≈ ∞ µ ° near the lamp",
    "the 2nd 🛋️ left of the ½ table", "Ⅻ roman twelve ①②③ circled", "١٢٣ arabic digits ४५६",
    "zero\u200bwidth space", "tab\tand\u2028line separator", "ß ẞ ﬁ ligature ǅ titlecase",
    "𝔣𝔯𝔞𝔨𝔱𝔲𝔯 mathematical letters", "emoji at the end 😀", "😀😃😄 emoji run",
]
WHITESPACE = [
    "  find  the chair", "find the chair  ", "find\t\tthe chair\n\nnear the door", "\nfind the chair",
    "   ", " ", "\n", "a \n b", "chair \t door", "line\r\nbreak", "multiple     spaces   here",
    "trailing tab\t", " leading space", "\u00a0\u00a0nbsp run", "end with newline\n",
]
CONTRACTIONS = [
    "it's", "it'S", "don't", "they're", "we've", "I'm", "we'll", "I'd", "it''s", "'s", "'", "''",
    "the chair's leg", "o'clock", "rock'n'roll", "'re 've 'm 'll 'd 't", "'RE 'VE", "'sand 'tis",
    "chair' s", "!'s", "a's b't c're",
]
DIGITS = ["1", "12", "123456789", "3.14159", "1,000", "2nd", "the 3rd chair", "42 chairs", "room 101b",
          "2024-05-01", "0.5m", "v2.0", "10x10", "1 2 3", "  7"]


def template_prompts(rng, count):
    out = []
    for _ in range(count):
        t = rng.choice(TEMPLATES)
        out.append(" ".join(t.format(a=rng.choice(ATTRIBUTES), o=rng.choice(OBJECTS), o2=rng.choice(OBJECTS),
                                     o3=rng.choice(OBJECTS), r=rng.choice(RELATIONS),
                                     n=rng.randint(1, 12)).split(" ")))
    return out


POOL = list("abcXYZ019 '\t\n.,!?-_()\"") + ["é", "ü", "中", "文", "😀", "\u0301", "\u00a0", "\u3000", "½",
                                               "٣", "Ω", "ß", "\u200b", "\u2028", "ǅ", "\x00", "\x7f",
                                               "\x1c", "\U0001d4d0", "\ufeff"]


def random_prompts(rng, count):
    return ["".join(rng.choice(POOL) for _ in range(rng.randint(1, 60))) for _ in range(count)]


def long_prompts():
    sentence = "find the red chair that is closest to the wooden table in the kitchen, please. "
    return [
        sentence * 30,                      # truncated well past 254 pieces
        "a" + " a" * 253,                   # exactly 254 pieces: not truncated
        "a" + " a" * 254,                   # 255 pieces: truncated
        "chair " * 127,                     # 253 pieces: 127 words and 126 inner spaces... see ids
        "a" * 20000,                        # one pre-token above max_word_bytes: chunked
        " " * 20000 + "x",                  # a whitespace run above max_word_bytes
        "é" * 9001,                         # 18002 bytes: the chunk cut must fall on a code point
        "中" * 6000,
        "".join(chr(0x61 + (i * 7) % 26) for i in range(17000)),  # a long letter run of varied text
    ]


def invalid_utf8():
    return [b"\xff", b"abc\xc3", b"\xed\xa0\x80 surrogate", b"\xc0\xaf overlong", b"\xf4\x90\x80\x80",
            b"find the chair \x80", b"\xe2\x82", b"ok text then \xf0\x9f\x98"]


def corpus(seed=7):
    """(bytes, description) pairs: str prompts encoded as UTF-8, then the invalid ones."""
    rng = random.Random(seed)
    texts = (template_prompts(rng, 260) + NON_ASCII + WHITESPACE + CONTRACTIONS + DIGITS +
             random_prompts(rng, 150) + long_prompts())
    return [(t.encode("utf-8"), t) for t in texts] + [(b, None) for b in invalid_utf8()]
