"""The paper's 7 policy-training classes (YCB objects), in catalog form."""

from __future__ import annotations

from decograsp.objects.parts import ALONG_X, ObjectClass, Part, lying, rgb

TRAIN_CLASSES: tuple[ObjectClass, ...] = (
    ObjectClass(
        name="detergent_bottle",
        set="train",
        parts=(
            Part("box", (0.095, 0.0115, 0.0325), (-0.0165, 0.0, 0.0325)),
            Part("cylinder", (0.0325, 0.095), (-0.0165, 0.0115, 0.0325), ALONG_X),
            Part("cylinder", (0.0325, 0.095), (-0.0165, -0.0115, 0.0325), ALONG_X),
            Part("ellipsoid", (0.03, 0.04, 0.03), (0.0785, 0.0, 0.0325)),
            Part(
                "cylinder",
                (0.014, 0.0175),
                (0.121, 0.0, 0.0325),
                ALONG_X,
                rgba=rgb(245, 245, 245),
            ),
        ),
        mass=1.131,
        rgba=rgb(100, 170, 230),
        source=(
            "YCB 021_bleach_cleanser: 250 mm x 98 mm x 65 mm, 1131 g; lying on its broad side, "
            "modelled 88 mm wide (not 98) to stay within the 90 mm grasp width of the RG2"
        ),
    ),
    ObjectClass(
        name="orange",
        set="train",
        parts=(Part("ellipsoid", (0.036, 0.036, 0.034), (0.0, 0.0, 0.034)),),
        mass=0.14,
        rgba=rgb(245, 130, 20),
        source="YCB 017_orange, diameter about 72 mm",
        symmetric=True,
    ),
    ObjectClass(
        name="round_can",
        set="train",
        parts=(
            Part("cylinder", (0.033, 0.0245), (0.0, 0.0, 0.0245), rgba=rgb(240, 240, 235)),
            Part("cylinder", (0.033, 0.025), (0.0, 0.0, 0.074)),
            Part("cylinder", (0.031, 0.001), (0.0, 0.0, 0.1), rgba=rgb(195, 195, 200)),
        ),
        mass=0.349,
        rgba=rgb(190, 25, 30),
        source=(
            "YCB 005_tomato_soup_can: diameter 66 mm, height 101 mm, 349 g; standing, red and "
            "white label, metal lid"
        ),
        symmetric=True,
    ),
    ObjectClass(
        name="rectangular_can",
        set="train",
        parts=(
            Part("box", (0.0485, 0.025, 0.04), (0.0, 0.0, 0.04)),
            Part("box", (0.046, 0.0225, 0.001), (0.0, 0.0, 0.081), rgba=rgb(215, 185, 90)),
        ),
        mass=0.37,
        rgba=rgb(25, 55, 145),
        source=(
            "YCB 010_potted_meat_can: 97 mm x 50 mm x 82 mm, 370 g; standing, blue label, golden "
            "lid"
        ),
    ),
    ObjectClass(
        name="cup",
        set="train",
        parts=(
            Part("cylinder", (0.04, 0.0405), (-0.005, 0.0, 0.0405)),
            Part("cylinder", (0.036, 0.0005), (-0.005, 0.0, 0.081), rgba=rgb(60, 15, 25)),
            Part("box", (0.0185, 0.006, 0.005), (0.0505, 0.0, 0.066)),
            Part("box", (0.0185, 0.006, 0.005), (0.0505, 0.0, 0.016)),
            Part("box", (0.005, 0.006, 0.03), (0.067, 0.0, 0.041)),
        ),
        mass=0.118,
        rgba=rgb(120, 25, 55),
        source=(
            "YCB 025_mug: 117 mm x 81 mm (body diameter 80 mm, handle 37 mm), 81 mm tall, 118 g; "
            "standing, handle along x"
        ),
    ),
    ObjectClass(
        name="pudding_box",
        set="train",
        parts=(
            Part("box", (0.055, 0.0175, 0.0445), (0.0, 0.0, 0.0445)),
            Part("box", (0.045, 0.0005, 0.03), (0.0, 0.0178, 0.0445), rgba=rgb(235, 235, 225)),
        ),
        mass=0.187,
        rgba=rgb(110, 65, 30),
        source=(
            "YCB 008_pudding_box: 110 mm x 89 mm x 35 mm, 187 g; standing on its long edge "
            "(lying flat, its 110 mm x 89 mm top view would give PCA no clear axis)"
        ),
    ),
    ObjectClass(
        name="electric_drill",
        set="train",
        parts=(
            Part(
                "cylinder",
                (0.028, 0.065),
                (0.0785, -0.007, 0.028),
                lying(90),
                rgba=rgb(220, 180, 30),
            ),
            Part(
                "cylinder",
                (0.019, 0.0125),
                (0.0785, 0.0705, 0.028),
                lying(90),
                rgba=rgb(150, 150, 155),
            ),
            Part("box", (0.055, 0.027, 0.018), (-0.0015, -0.007, 0.024)),
            Part("box", (0.035, 0.05, 0.0375), (-0.0915, 0.003, 0.0375)),
            Part("box", (0.009, 0.006, 0.01), (0.0395, 0.026, 0.024), rgba=rgb(220, 180, 30)),
        ),
        mass=0.895,
        rgba=rgb(35, 35, 38),
        source=(
            "YCB 035_power_drill: cordless drill, about 230 mm (battery to top) x 155 mm (back "
            "to chuck), 895 g; lying on its side, handle along x, chuck towards +y"
        ),
    ),
)
