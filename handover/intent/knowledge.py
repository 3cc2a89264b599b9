"""What the robot knows about the 16 catalogue objects, written from common knowledge.

Each entry says what people call the object, what it is made of (its parts), what one
does with it and in which situations one asks for it. The embedded intent backend uses
it twice: the `cues` feed exact lexical evidence (stemmed words and short phrases), and
the `sentences` (descriptions, uses, scenes) are embedded with MiniLM so that a request
that names none of those words can still be matched by meaning.

This file was written before the development set (``devset.jsonl``) and independently of
it: it describes the objects, it does not copy requests. Keep it that way: a fix here
must be a fact about the object, not a sentence lifted from the dev set.

Lexical weights: `names` are decisive (the person named the object), `cues` are words a
request about the object tends to contain (what it acts on, what it holds), `parts` are
its components ("blade" is shared by the knife and the scissors and so counts for both,
split). Words shared by several objects are down-weighted by the number that share them.
"""

from __future__ import annotations

from dataclasses import dataclass

from handover.objects import OBJECT_IDS

__all__ = [
    "ObjectKnowledge",
    "KNOWLEDGE",
    "TEMPLATE_NAMES",
    "NOT_IN_CATALOGUE",
    "knowledge_for",
]


@dataclass(frozen=True)
class ObjectKnowledge:
    object_id: str
    names: tuple[str, ...]  # what people call it; the first is the template name
    parts: tuple[str, ...]  # its components, as a person would name them
    cues: tuple[str, ...]  # words/short phrases a request for it tends to contain
    uses: tuple[str, ...]  # what one does with it (verb phrases)
    scenes: tuple[str, ...]  # situations in which one needs it (sentences)
    description: str  # what it looks like

    @property
    def template_name(self) -> str:
        return self.names[0]

    def sentences(self) -> tuple[str, ...]:
        """The texts embedded for meaning-based matching."""
        name = self.template_name
        out = [f"the {n}" for n in self.names]
        out.append(self.description)
        out += [f"I need the {name} to {u}" for u in self.uses]
        out += [f"I want to {u}" for u in self.uses]
        out += list(self.scenes)
        return tuple(out)


_K = [
    ObjectKnowledge(
        "bottle",
        names=("bottle", "water bottle", "flask", "drinking bottle", "sports bottle"),
        parts=("cap", "lid", "neck", "screw cap", "twist off cap", "twist off lid", "spout"),
        cues=("water", "thirsty", "thirst", "hydrate", "hydration", "dehydrated", "parched", "dry mouth",
              "sip of water", "drink of water", "refill", "gym", "workout", "hike", "pills", "medicine",
              "swallow", "mineral water", "sparkling water", "still water", "pill", "twist off", "drink more", "fluids"),
        uses=("drink water", "quench my thirst", "take a pill with water", "stay hydrated", "water the plants",
              "carry water on a hike", "have a sip of water after exercise"),
        scenes=("My throat is dry and I am thirsty.", "I just came back from a run and I am sweating.",
                "I have to swallow this tablet.", "I need something to drink that is not hot.",
                "The plants on the windowsill look dry.", "I want to stay hydrated while I work."),
        description="a tall plastic cylinder with a narrow neck and a screw cap, filled with water",
    ),
    ObjectKnowledge(
        "bowl",
        names=("bowl", "dish", "salad bowl", "cereal bowl", "soup bowl", "mixing bowl"),
        parts=("rim", "bottom", "wall"),
        cues=("cereal", "soup", "salad", "porridge", "oatmeal", "muesli", "granola", "noodles", "ramen",
              "rice", "stew", "broth", "chili", "popcorn", "snacks", "chips", "fruit salad", "whisk", "mix",
              "batter", "dough", "eggs", "serve", "yogurt", "ice cream", "pudding", "feed the cat",
              "feed the dog", "leftovers", "milk and cereal", "crisps", "nuts", "spoon"),
        uses=("eat cereal with milk", "serve soup", "toss a salad", "mix cake batter", "hold snacks",
              "whisk eggs", "serve rice or noodles", "eat breakfast", "fill with popcorn for a movie"),
        scenes=("I am making breakfast and the milk is ready.", "The soup is hot on the stove.",
                "I want to prepare a salad for dinner.", "We are baking a cake and need to mix the batter.",
                "I want to put the chips out for the guests.", "Dinner is ready, let me serve it."),
        description="a round open dish, wide at the top, for food you eat with a spoon",
    ),
    ObjectKnowledge(
        "can",
        names=("can", "soda can", "soda", "tin", "coke", "cola", "pop", "soft drink", "beer can", "energy drink",
               "drink can", "aluminium can", "aluminum can"),
        parts=("tab", "pull tab", "ring pull", "top", "body"),
        cues=("soda", "fizzy", "carbonated", "bubbles", "sugary", "sparkling", "cold drink", "beer",
              "lemonade", "ginger ale", "sprite", "pepsi", "fanta", "caffeine boost", "energy", "sugar",
              "pop the tab", "crack open", "burp", "party", "pizza", "movie", "fridge", "caffeine", "sweet",
              "sweet drink", "bubbly", "chilled"),
        uses=("drink a cold soda", "open a fizzy drink", "have a soft drink with lunch", "drink a beer",
              "get a sugar boost", "crack one open with pizza"),
        scenes=("It's hot outside and I want something cold and fizzy.", "The pizza arrived, I want a cola with it.",
                "I need a sugar rush to stay awake.", "We are watching the game and want a drink from the fridge."),
        description="a small aluminium cylinder with a pull tab on top, holding a fizzy drink",
    ),
    ObjectKnowledge(
        "cup",
        names=("cup", "mug", "coffee mug", "teacup", "coffee cup", "tea cup"),
        parts=("handle", "rim"),
        cues=("coffee", "tea", "latte", "espresso", "cappuccino", "cocoa", "hot chocolate", "hot drink",
              "caffeine", "kettle", "brew", "pour", "warm drink", "herbal", "chamomile", "teabag", "tea bag",
              "milk", "sugar", "morning", "sleepy", "tired", "wake up", "break", "hot water", "sip", "pick me up",
              "energy", "long day", "brew", "cuppa"),
        uses=("drink coffee", "pour some tea", "have a hot chocolate", "warm my hands with a hot drink",
              "make a cup of tea", "sip a latte", "hold a hot drink by the handle"),
        scenes=("The kettle just boiled.", "I'm still sleepy this morning and need my caffeine.",
                "The coffee machine is done brewing.", "It's cold and I'd love something warm to sip.",
                "Time for our afternoon tea break."),
        description="a ceramic cup with a handle on the side, for hot drinks",
    ),
    ObjectKnowledge(
        "dispenser",
        names=("dispenser", "soap dispenser", "soap", "hand soap", "pump bottle", "lotion dispenser",
               "sanitizer", "hand sanitizer", "lotion", "liquid soap", "pump"),
        parts=("pump", "pump head", "nozzle", "press"),
        cues=("wash my hands", "wash hands", "hand wash", "dirty hands", "greasy", "sticky", "germs", "germ",
              "sanitize", "disinfect", "hygiene", "lather", "soap", "lotion", "moisturize", "moisturise",
              "dry skin", "cream", "shampoo", "pump", "squirt", "sink", "bathroom", "clean my hands",
              "oily", "grime", "after the toilet", "hand cream", "foam", "rinse", "squeeze", "push down",
              "press down", "chapped", "rough skin", "cracked skin", "dry hands"),
        uses=("wash my hands with soap", "pump some liquid soap", "put lotion on dry skin",
              "clean greasy hands", "sanitize my hands", "get rid of germs before cooking"),
        scenes=("My hands are covered in grease from the bike chain.", "I'm about to cook and my hands are dirty.",
                "My skin is so dry it's cracking.", "I touched raw chicken and need to clean up.",
                "We are at the sink and the hands are sticky."),
        description="a plastic bottle with a pump head on top that squirts liquid soap or lotion",
    ),
    ObjectKnowledge(
        "eyeglasses",
        names=("eyeglasses", "glasses", "spectacles", "specs", "reading glasses", "eyewear", "sunglasses",
               "bifocals", "shades", "readers"),
        parts=("lens", "lenses", "frame", "temple", "arms", "bridge", "hinge", "nose pads"),
        cues=("read", "reading", "small print", "fine print", "tiny letters", "tiny text", "blurry", "blurred",
              "can't see", "cannot see", "short sighted", "nearsighted", "farsighted", "long sighted",
              "eyesight", "vision", "eyes", "squint", "squinting", "menu", "newspaper", "label", "book",
              "prescription", "optician", "focus my eyes", "see clearly", "fuzzy", "too small to read", "sun",
              "glare", "bright", "too small", "letters", "text", "words", "print", "see"),
        uses=("read the small print", "see clearly", "read a book", "read the label", "see the screen sharply",
              "protect my eyes from the sun", "stop squinting"),
        scenes=("The letters on this page are a blur.", "I can't make out the ingredients on the label.",
                "Everything close up looks fuzzy to me.", "I want to read the newspaper.",
                "The sun is so bright I can barely open my eyes."),
        description="a frame with two lenses, a bridge over the nose and two arms resting on the ears",
    ),
    ObjectKnowledge(
        "game_controller",
        names=("game controller", "controller", "gamepad", "joystick", "joypad", "controller pad",
               "xbox controller", "playstation controller", "ps5 controller", "console controller"),
        parts=("buttons", "thumbsticks", "thumbstick", "joystick", "trigger", "triggers", "d-pad", "grips"),
        cues=("game", "games", "gaming", "gamer", "play", "video game", "console", "xbox", "playstation",
              "nintendo", "switch", "level", "boss", "player", "multiplayer", "co-op", "fortnite", "minecraft",
              "mario", "fifa", "racing game", "shooter", "respawn", "high score", "match", "round", "quest",
              "lobby", "online", "twitch", "stream", "arcade", "press start", "controller", "play station",
              "life", "lives", "extra life", "game over", "my turn", "my go", "checkpoint", "save point"),
        uses=("play video games", "beat the final boss", "play a racing game", "play online with friends",
              "control the character on screen", "start a new level", "play on the console"),
        scenes=("The console is on and the game is loading.", "My friends are waiting for me in the lobby.",
                "I want to beat my high score tonight.", "It's my turn to play.",
                "I want to relax with a round of video games after work."),
        description="a handheld pad with two grips, thumbsticks and buttons, for playing video games",
    ),
    ObjectKnowledge(
        "headphones",
        names=("headphones", "headset", "earphones", "over-ear headphones", "headphone",
               "noise cancelling headphones", "ear muffs", "earbuds"),
        parts=("headband", "ear cups", "ear cushions", "cushions", "cable", "band"),
        cues=("music", "song", "songs", "listen", "listening", "podcast", "audiobook", "playlist", "album",
              "spotify", "radio", "noise", "noisy", "loud", "quiet", "silence", "concentrate", "focus",
              "drown out", "block out", "call", "meeting", "zoom", "video call", "sound", "audio", "volume",
              "bass", "tune", "tunes", "beats", "ears", "hear", "disturb", "neighbours", "snoring", "flight",
              "plane", "mix", "dj", "lecture", "commute", "train", "bus", "metro", "gym"),
        uses=("listen to music", "listen to a podcast", "block out noise", "take a video call",
              "hear the audio without disturbing others", "concentrate in a noisy room", "listen to an audiobook"),
        scenes=("The office is too loud to concentrate.", "I want to hear my new playlist.",
                "My meeting starts in one minute and I need to hear them.",
                "The baby is asleep so I can't play sound on the speakers.",
                "The construction noise outside is driving me crazy."),
        description="a padded headband with two ear cups that cover the ears",
    ),
    ObjectKnowledge(
        "binoculars",
        names=("binoculars", "field glasses", "opera glasses", "binocs", "binos", "spyglass", "telescope",
               "zoom glasses"),
        parts=("barrels", "eyepieces", "eyepiece", "focus wheel", "lenses", "objective"),
        cues=("far", "far away", "distance", "distant", "faraway", "horizon", "zoom", "magnify", "closer look",
              "bird", "birds", "birdwatching", "bird watching", "hawk", "eagle", "owl", "wildlife", "deer",
              "safari", "animals", "hunting", "stadium", "concert", "opera", "stage", "ship", "boat", "sea",
              "mountain", "peak", "summit", "valley", "across the", "other side", "scout", "spy", "stars",
              "moon", "sky", "tiny dot", "up close", "enlarge", "observe", "lookout", "view", "landscape",
              "hill", "field"),
        uses=("watch birds far away", "see things in the distance", "look at the mountains",
              "watch the game from the stands", "spot wildlife", "look at the ships at sea",
              "get a closer view of something far off"),
        scenes=("There is a hawk circling way up there.", "I can't see what's happening on the stage from up here.",
                "What is that boat on the horizon?", "Look, deer at the edge of the forest!",
                "We are on the summit and the view is wide open."),
        description="two parallel tubes with lenses joined by a hinge, held to both eyes to see far away",
    ),
    ObjectKnowledge(
        "drill",
        names=("drill", "cordless drill", "power drill", "electric drill", "drill driver", "hammer drill",
               "impact driver", "driller"),
        parts=("chuck", "drill bit", "bit", "battery", "trigger", "grip", "motor", "pistol grip", "battery pack"),
        cues=("hole", "holes", "drill", "drilling", "bore", "wall", "concrete", "brick", "plaster", "tile",
              "plywood", "dowel", "anchor", "plug", "wall plug", "mount", "mounting", "hang", "shelf", "shelves",
              "bracket", "tv mount", "curtain rod", "curtain", "rail", "power tool", "battery", "pilot hole", "blinds",
              "electric", "battery powered", "cordless", "rechargeable",
              "countersink", "masonry", "renovate", "diy", "cabinet", "drywall", "spin", "bits", "studs"),
        uses=("drill a hole in the wall", "bore a hole", "hang a shelf", "mount a TV bracket",
              "put up curtain rails", "drive in long screws quickly", "drill into concrete or brick"),
        scenes=("I'm putting up a shelf in the living room.", "We need holes in this brick wall for the anchors.",
                "The TV bracket has to go on the wall.", "I have to make a hole through this plank.",
                "The curtain rail needs mounting above the window."),
        description="a pistol-shaped power tool with a trigger, a battery and a spinning chuck holding a bit",
    ),
    ObjectKnowledge(
        "hammer",
        names=("hammer", "claw hammer", "mallet", "sledgehammer", "sledge", "gavel"),
        parts=("head", "claw", "handle", "striking face", "face"),
        cues=("nail", "nails", "hit", "strike", "pound", "bang", "knock", "whack", "smash", "tap", "drive",
              "hammer", "tack", "tacks", "peg", "pegs", "stake", "tent", "fence", "picture frame",
              "hang a picture", "board", "plank", "wood", "carpentry", "carpenter", "crack",
              "walnut", "flatten", "dent", "bash", "nail in", "break"),
        uses=("drive a nail into the wall", "hang a picture frame", "knock in a tent peg", "pull out a nail with the claw",
              "hit something hard", "pound a stake into the ground", "nail two boards together", "crack nuts"),
        scenes=("This picture frame should go up on that wall.", "The tent pegs won't go into the hard ground.",
                "A nail is sticking out of the floorboard.", "We are building a wooden birdhouse.",
                "The fence board came loose."),
        description="a heavy metal head on a long handle, with a flat striking face and a claw",
    ),
    ObjectKnowledge(
        "knife",
        names=("knife", "kitchen knife", "chef's knife", "chef knife", "bread knife", "paring knife",
               "carving knife", "blade", "cutter", "steak knife", "butter knife", "pocket knife"),
        parts=("blade", "edge", "handle", "tip", "point"),
        cues=("slice", "slices", "chop", "dice", "mince", "peel", "carve", "fillet", "spread", "bread",
              "loaf", "vegetables", "veggies", "onion", "onions", "carrot", "carrots", "tomato", "tomatoes",
              "potato", "potatoes", "garlic", "cucumber", "pepper", "apple", "fruit", "meat", "steak", "chicken",
              "roast", "turkey", "cheese", "butter", "cake", "pie", "sandwich", "cutting board", "chopping board",
              "kitchen", "cook", "cooking", "recipe", "dinner", "lunch", "sharp", "pieces", "halves", "in half",
              "wedges", "cubes", "melon", "watermelon", "lemon", "lime", "avocado", "pizza", "open the box",
              "box", "package", "parcel", "cardboard", "string", "rope", "cut"),
        uses=("slice bread", "cut vegetables", "chop onions", "carve the roast", "peel an apple",
              "spread butter on toast", "cut the cake", "dice tomatoes", "cut meat into pieces",
              "open a cardboard box"),
        scenes=("The vegetables for the stir fry are still whole.", "Everyone wants a slice of the birthday cake.",
                "The loaf of bread is fresh from the bakery.", "The recipe says to dice the onion finely.",
                "The roast chicken is ready to be served.", "The steak is too big to eat in one piece."),
        description="a long sharp steel blade with a handle, used in the kitchen to cut food",
    ),
    ObjectKnowledge(
        "pincer",
        names=("pincer", "pliers", "pincers", "pair of pliers", "needle-nose pliers", "needle nose pliers",
               "wire cutters", "nippers", "tongs", "side cutters", "combination pliers", "grips"),
        parts=("jaws", "jaw", "pivot", "handles", "cutting edge", "grip"),
        cues=("wire", "wires", "cable", "bend", "bending", "twist", "grip", "grab", "clamp", "pinch",
              "squeeze", "nut", "nuts", "bolt", "bolts", "pull", "pull out", "yank", "nail", "staple", "staples",
              "stuck", "tight", "jammed", "hold tight", "tiny", "small part", "electronics", "electrician",
              "jewelry", "jewellery", "bead", "beads", "clasp", "hook", "fishhook", "fish hook", "spring", "pin",
              "strip", "snip", "loosen", "tighten", "crimp", "plumbing", "pipe", "faucet", "straighten",
              "splinter", "wrench", "spanner"),
        uses=("bend a piece of wire", "grip a small nut", "pull out a nail", "twist two wires together",
              "hold a tiny part firmly", "pull out a stuck staple", "cut a thin wire", "loosen a tight bolt",
              "straighten a bent pin"),
        scenes=("This wire needs a loop at the end.", "The nut is too small to turn with my fingers.",
                "A bent nail is stuck in the board and won't come out.", "I'm fixing the necklace clasp.",
                "The electrician asked for something to strip the cable."),
        description="two metal jaws on a pivot with two long handles, squeezed to grip, bend or cut",
    ),
    ObjectKnowledge(
        "scissors",
        names=("scissors", "pair of scissors", "shears", "scissor", "snips", "clippers", "trimmers"),
        parts=("blades", "blade", "finger loops", "loops", "handles", "pivot", "finger holes", "rings"),
        cues=("cut", "cutting", "snip", "trim", "clip", "ribbon", "paper", "tape", "wrapping", "wrapping paper",
              "gift", "present", "wrap", "card", "cardboard", "fabric", "cloth", "thread", "yarn", "string",
              "sewing", "sew", "hem", "craft", "crafts", "crafting", "collage", "coupon", "coupons", "cut out",
              "magazine", "photo", "label", "tag", "price tag", "hair", "fringe", "bangs", "haircut", "nails",
              "flowers", "stems", "herbs", "bag", "packaging", "envelope", "sticker", "shape", "pattern",
              "origami", "scrapbook", "school project", "along the line", "dotted line", "two loops",
              "finger holes"),
        uses=("cut a ribbon", "cut paper", "cut the tape", "cut wrapping paper for a present", "trim a thread",
              "cut out a coupon", "cut fabric for sewing", "trim my fringe", "cut open a plastic bag",
              "snip the price tag off", "cut shapes for a craft project", "cut flower stems"),
        scenes=("I'm wrapping a birthday present.", "The kids are doing a craft project with paper.",
                "There's a loose thread hanging from my sleeve.", "This tag on my new shirt is itchy.",
                "I want to cut this picture out of the magazine.", "The sewing pattern is pinned to the fabric."),
        description="two blades joined at a pivot with two finger loops that you open and close",
    ),
    ObjectKnowledge(
        "screwdriver",
        names=("screwdriver", "screw driver", "phillips", "flathead", "flat head", "phillips head",
               "philips", "torx", "driver"),
        parts=("shaft", "tip", "handle", "head", "bit"),
        cues=("screw", "screws", "unscrew", "screw in", "loosen", "tighten", "turn", "twist",
              "assemble", "assembly", "ikea", "flat pack", "furniture", "cabinet", "hinge", "hinges", "door",
              "handle", "knob", "battery cover", "battery compartment", "remote", "toy", "toys", "back cover",
              "panel", "cover plate", "light switch", "socket", "outlet", "electronics", "laptop", "computer",
              "case", "glasses", "wobbly", "loose", "rattle", "pry", "lever", "paint can", "lid", "phillips",
              "cross", "slot", "slotted", "desk", "chair", "bed frame", "crib", "bookcase", "instructions"),
        uses=("tighten a loose screw", "unscrew a panel", "assemble flat-pack furniture",
              "open the battery compartment of a toy", "fix a wobbly chair", "take off the switch cover",
              "tighten the hinge of a door", "pry open a paint can"),
        scenes=("The new bookcase came in a flat box with instructions.", "The door hinge is squeaking and loose.",
                "The kid's toy needs new batteries, but the cover is held by a tiny screw.",
                "My chair wobbles because something came loose.", "The cover plate on the wall switch has to come off."),
        description="a handle with a long thin metal shaft ending in a flat or cross-shaped tip for screws",
    ),
    ObjectKnowledge(
        "toothbrush",
        names=("toothbrush", "tooth brush", "electric toothbrush", "brush"),
        parts=("bristles", "head", "handle", "neck"),
        cues=("teeth", "tooth", "brush my teeth", "brushing", "dentist", "dental", "toothpaste", "paste",
              "floss", "gums", "cavity", "cavities", "plaque", "breath", "bad breath", "morning breath",
              "mouth", "mouthwash", "minty", "mint", "fresh breath", "oral", "smile", "bedtime", "before bed",
              "garlic breath", "braces", "scrub", "grout", "sink", "bathroom", "tartar", "enamel", "whitening", "bristly"),
        uses=("brush my teeth", "clean my teeth before bed", "freshen my breath", "brush after breakfast",
              "scrub the tile grout", "get food out of my teeth"),
        scenes=("I just woke up and my breath is awful.", "It's bedtime and I still have to do my teeth.",
                "The dentist told me to brush twice a day.", "I ate garlic and have a date in an hour.",
                "I'm standing at the bathroom sink with the toothpaste."),
        description="a small plastic handle with a head of bristles, used with toothpaste",
    ),
]

KNOWLEDGE: dict[str, ObjectKnowledge] = {k.object_id: k for k in _K}
assert tuple(KNOWLEDGE) == tuple(OBJECT_IDS), "the knowledge base must cover the catalogue, in order"

# The name used in the paper's template sentence, "Pass the <name> to the <hand> hand of human".
TEMPLATE_NAMES: dict[str, str] = {oid: k.template_name for oid, k in KNOWLEDGE.items()}

# Household things a person may ask for that the catalogue lacks. A request that names
# one of them (and no catalogue object) is answered "not in the catalogue", never guessed.
# None of these may be a name of a catalogue object; contents ("water", "soap") are not here
# because they do point at a catalogue object.
NOT_IN_CATALOGUE: tuple[str, ...] = (
    "spoon", "fork", "teaspoon", "tablespoon", "ladle", "spatula", "whisk", "chopsticks", "plate", "saucer",
    "tray", "pan", "frying pan", "pot", "saucepan", "kettle", "teapot", "jar", "straw", "napkin", "towel",
    "sponge", "pen", "pencil", "marker", "crayon", "eraser", "ruler", "stapler", "notebook", "book",
    "phone", "smartphone", "mobile", "tablet", "laptop", "charger", "mouse", "keyboard", "remote",
    "remote control", "tv remote", "camera", "watch", "keys", "key", "wallet", "purse", "bag", "umbrella",
    "hat", "comb", "hairbrush", "hair dryer", "razor", "toothpaste", "floss", "wrench", "spanner", "saw",
    "chisel", "tape measure", "measuring tape", "level", "file", "sandpaper", "glue", "tape", "stapler",
    "flashlight", "torch", "lighter", "candle", "ball", "doll", "toy", "blanket", "pillow", "shoe", "sock",
    "glove", "gloves", "needle", "thread", "tissue", "tissues", "broom", "mop", "bucket", "box", "pillbox",
    "thermometer", "banana", "apple", "sandwich", "plant", "vase",
    "gun", "pistol", "rifle", "weapon", "sword", "axe", "firearm", "grenade", "bomb",
)


def knowledge_for(object_id: str) -> ObjectKnowledge:
    return KNOWLEDGE[object_id]
