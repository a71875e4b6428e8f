"""The 21 evaluation-world classes: what perception learns and the policy never sees."""

from __future__ import annotations

from decograsp.objects.parts import ALONG_X, ObjectClass, Part, lying, rgb, turned

WORLD_CLASSES: tuple[ObjectClass, ...] = (
    ObjectClass(
        name="corn",
        set="world",
        parts=(
            Part("capsule", (0.024, 0.07), (0.014, 0.0, 0.024), ALONG_X),
            Part("ellipsoid", (0.03, 0.02, 0.012), (-0.086, 0.0, 0.012), rgba=rgb(110, 150, 60)),
        ),
        mass=0.25,
        rgba=rgb(235, 190, 50),
        source=(
            "Ear of corn, cob about 190 mm x 48 mm, with husk leaves at the stalk end (225 mm "
            "overall)"
        ),
    ),
    ObjectClass(
        name="red_pepper",
        set="world",
        parts=(
            Part("ellipsoid", (0.038, 0.037, 0.034), (0.0, 0.0, 0.038)),
            Part("sphere", (0.018,), (0.018, 0.0, 0.018)),
            Part("sphere", (0.018,), (-0.009, 0.0156, 0.018)),
            Part("sphere", (0.018,), (-0.009, -0.0156, 0.018)),
            Part("ellipsoid", (0.014, 0.014, 0.005), (0.0, 0.0, 0.071), rgba=rgb(60, 120, 40)),
            Part("cylinder", (0.004, 0.008), (0.0, 0.0, 0.08), rgba=rgb(60, 120, 40)),
        ),
        mass=0.17,
        rgba=rgb(225, 25, 15),
        source=(
            "Red bell pepper, about 76 mm wide and 88 mm tall with the stem; standing on its lobes"
        ),
        symmetric=True,
    ),
    ObjectClass(
        name="toy_mouse",
        set="world",
        parts=(
            Part("ellipsoid", (0.05, 0.03, 0.024), (-0.0035, 0.0, 0.024)),
            Part("ellipsoid", (0.026, 0.02, 0.018), (0.0445, 0.0, 0.018)),
            Part("sphere", (0.005,), (0.0715, 0.0, 0.018), rgba=rgb(235, 160, 170)),
            Part(
                "ellipsoid", (0.004, 0.012, 0.012), (0.0365, 0.015, 0.04), rgba=rgb(235, 160, 170)
            ),
            Part(
                "ellipsoid", (0.004, 0.012, 0.012), (0.0365, -0.015, 0.04), rgba=rgb(235, 160, 170)
            ),
            Part("capsule", (0.003, 0.03), (-0.0835, 0.0, 0.003), ALONG_X, rgba=rgb(235, 160, 170)),
        ),
        mass=0.06,
        rgba=rgb(140, 125, 115),
        source=(
            "Plush toy mouse, about 130 mm long (190 mm with the tail), 60 mm wide, 52 mm tall, "
            "pink ears, nose and tail"
        ),
    ),
    ObjectClass(
        name="banana",
        set="world",
        parts=(
            Part("capsule", (0.018, 0.025), (-0.0025, -0.01, 0.018), ALONG_X),
            Part("capsule", (0.017, 0.026), (0.0461, 0.001, 0.017), lying(25)),
            Part("capsule", (0.017, 0.026), (-0.0511, 0.001, 0.017), lying(-25)),
            Part(
                "capsule", (0.006, 0.01), (0.0869, 0.022, 0.017), lying(30), rgba=rgb(110, 90, 40)
            ),
            Part("sphere", (0.008,), (-0.0855, 0.0171, 0.017), rgba=rgb(80, 60, 30)),
        ),
        mass=0.12,
        rgba=rgb(245, 225, 100),
        source=(
            "Banana (like YCB 011_banana), about 195 mm tip to stalk and 36 mm thick, curved, "
            "lying flat"
        ),
    ),
    ObjectClass(
        name="apple",
        set="world",
        parts=(
            Part("ellipsoid", (0.038, 0.038, 0.035), (0.0, 0.0, 0.035)),
            Part("cylinder", (0.003, 0.008), (0.0, 0.0, 0.072), rgba=rgb(100, 70, 40)),
        ),
        mass=0.18,
        rgba=rgb(150, 200, 50),
        source="Green apple, about 76 mm wide and 70 mm tall, with its stem",
        symmetric=True,
    ),
    ObjectClass(
        name="lemon",
        set="world",
        parts=(
            Part("ellipsoid", (0.036, 0.029, 0.029), (0.0, 0.0, 0.029)),
            Part("sphere", (0.008,), (0.036, 0.0, 0.029)),
            Part("sphere", (0.008,), (-0.036, 0.0, 0.029)),
        ),
        mass=0.1,
        rgba=rgb(250, 245, 30),
        source="Lemon, about 88 mm x 58 mm, lying on its side",
    ),
    ObjectClass(
        name="carrot",
        set="world",
        parts=(
            Part("capsule", (0.016, 0.012), (0.0375, 0.0, 0.016), ALONG_X),
            Part("ellipsoid", (0.07, 0.0155, 0.016), (-0.0105, 0.0, 0.016)),
            Part("ellipsoid", (0.05, 0.009, 0.009), (-0.0605, 0.0, 0.012)),
            Part(
                "ellipsoid",
                (0.022, 0.009, 0.007),
                (0.0655, 0.005, 0.016),
                turned(10),
                rgba=rgb(70, 140, 50),
            ),
            Part(
                "ellipsoid",
                (0.022, 0.009, 0.007),
                (0.0655, -0.005, 0.016),
                turned(-10),
                rgba=rgb(70, 140, 50),
            ),
        ),
        mass=0.07,
        rgba=rgb(230, 95, 25),
        source="Carrot, about 185 mm long with its leaf stub and 32 mm thick at the top",
    ),
    ObjectClass(
        name="cucumber",
        set="world",
        parts=(
            Part("capsule", (0.022, 0.08), (-0.001, 0.0, 0.022), ALONG_X),
            Part("cylinder", (0.005, 0.004), (0.103, 0.0, 0.022), ALONG_X, rgba=rgb(120, 150, 70)),
        ),
        mass=0.3,
        rgba=rgb(40, 95, 40),
        source="Cucumber, about 210 mm long with its stalk, 44 mm thick",
    ),
    ObjectClass(
        name="eggplant",
        set="world",
        parts=(
            Part("ellipsoid", (0.065, 0.038, 0.036), (-0.0235, 0.0, 0.036)),
            Part("ellipsoid", (0.045, 0.028, 0.026), (0.0365, 0.0, 0.026)),
            Part("ellipsoid", (0.014, 0.026, 0.024), (0.0745, 0.0, 0.03), rgba=rgb(70, 120, 50)),
            Part("cylinder", (0.006, 0.014), (0.0965, 0.0, 0.03), ALONG_X, rgba=rgb(70, 120, 50)),
        ),
        mass=0.35,
        rgba=rgb(75, 30, 85),
        source="Eggplant, about 200 mm long and 76 mm thick, with a green calyx and stem",
    ),
    ObjectClass(
        name="potato",
        set="world",
        parts=(
            Part("ellipsoid", (0.045, 0.033, 0.025), (-0.0125, -0.001, 0.025)),
            Part("ellipsoid", (0.035, 0.029, 0.022), (0.0245, 0.002, 0.022), turned(3)),
        ),
        mass=0.2,
        rgba=rgb(185, 150, 100),
        source="Potato, about 115 mm x 65 mm x 50 mm, lying on its flat side",
    ),
    ObjectClass(
        name="toothpaste",
        set="world",
        parts=(
            Part("ellipsoid", (0.07, 0.022, 0.016), (0.0, 0.0, 0.016)),
            Part("box", (0.009, 0.025, 0.002), (-0.072, 0.0, 0.016)),
            Part("cylinder", (0.01, 0.005), (0.071, 0.0, 0.016), ALONG_X, rgba=rgb(245, 245, 245)),
            Part("cylinder", (0.014, 0.01), (0.085, 0.0, 0.016), ALONG_X, rgba=rgb(245, 245, 245)),
        ),
        mass=0.13,
        rgba=rgb(40, 170, 170),
        source="Toothpaste tube, about 180 mm x 50 mm x 32 mm, lying flat, white cap",
    ),
    ObjectClass(
        name="soap_bar",
        set="world",
        parts=(
            Part("box", (0.015, 0.03, 0.013), (0.0, 0.0, 0.013)),
            Part("cylinder", (0.03, 0.013), (0.015, 0.0, 0.013)),
            Part("cylinder", (0.03, 0.013), (-0.015, 0.0, 0.013)),
            Part("ellipsoid", (0.04, 0.025, 0.004), (0.0, 0.0, 0.026)),
        ),
        mass=0.12,
        rgba=rgb(240, 170, 195),
        source="Oval bar of soap, 90 mm x 60 mm x 30 mm",
    ),
    ObjectClass(
        name="screwdriver",
        set="world",
        parts=(
            Part("cylinder", (0.015, 0.045), (-0.016, 0.0, 0.015), ALONG_X),
            Part("cylinder", (0.0155, 0.008), (-0.069, 0.0, 0.0155), ALONG_X, rgba=rgb(30, 30, 30)),
            Part("cylinder", (0.008, 0.005), (0.034, 0.0, 0.0155), ALONG_X, rgba=rgb(30, 30, 30)),
            Part("cylinder", (0.003, 0.06), (0.099, 0.0, 0.0155), ALONG_X, rgba=rgb(180, 180, 185)),
            Part("box", (0.006, 0.0035, 0.0008), (0.165, 0.0, 0.0155), rgba=rgb(180, 180, 185)),
        ),
        mass=0.1,
        rgba=rgb(40, 110, 200),
        source="Flat-head screwdriver, 250 mm long, handle 30 mm thick",
    ),
    ObjectClass(
        name="sponge",
        set="world",
        parts=(
            Part("box", (0.0475, 0.0325, 0.011), (0.0, 0.0, 0.011)),
            Part("box", (0.0475, 0.0325, 0.004), (0.0, 0.0, 0.026), rgba=rgb(30, 140, 70)),
        ),
        mass=0.02,
        rgba=rgb(250, 215, 140),
        source="Kitchen sponge, 95 mm x 65 mm x 30 mm, green scouring layer on top",
    ),
    ObjectClass(
        name="milk_carton",
        set="world",
        parts=(
            Part("box", (0.0975, 0.035, 0.035), (-0.009, 0.0, 0.035)),
            Part(
                "box",
                (0.02475, 0.02475, 0.035),
                (0.0885, 0.0, 0.035),
                turned(45),
                rgba=rgb(60, 110, 200),
            ),
            Part("box", (0.005, 0.0015, 0.035), (0.1275, 0.0, 0.035), rgba=rgb(60, 110, 200)),
        ),
        mass=1.06,
        rgba=rgb(245, 245, 245),
        source=(
            "1 l gable-top milk carton, 70 mm x 70 mm x 195 mm plus the gable, lying on its side"
        ),
    ),
    ObjectClass(
        name="juice_box",
        set="world",
        parts=(
            Part("box", (0.0525, 0.0325, 0.02), (0.0, 0.0, 0.02)),
            Part(
                "capsule", (0.0035, 0.04), (0.0, 0.012, 0.0435), lying(8), rgba=rgb(245, 245, 240)
            ),
        ),
        mass=0.27,
        rgba=rgb(120, 60, 160),
        source="250 ml juice box, 105 mm x 65 mm x 40 mm, lying on its front, straw on top",
    ),
    ObjectClass(
        name="yogurt_cup",
        set="world",
        parts=(
            Part("cylinder", (0.028, 0.015), (0.0, 0.0, 0.015)),
            Part("cylinder", (0.032, 0.015), (0.0, 0.0, 0.045)),
            Part("cylinder", (0.035, 0.001), (0.0, 0.0, 0.061), rgba=rgb(230, 120, 160)),
        ),
        mass=0.16,
        rgba=rgb(240, 235, 215),
        source="Yogurt cup, 70 mm across the lid, 62 mm tall, pink foil lid",
        symmetric=True,
    ),
    ObjectClass(
        name="remote_control",
        set="world",
        parts=(
            Part("box", (0.09, 0.025, 0.011), (0.0, 0.0, 0.011)),
            Part("cylinder", (0.005, 0.001), (0.072, 0.0, 0.0225), rgba=rgb(220, 40, 40)),
            Part("cylinder", (0.012, 0.001), (0.04, 0.0, 0.0225), rgba=rgb(170, 170, 175)),
            Part("box", (0.035, 0.016, 0.001), (-0.02, 0.0, 0.0225), rgba=rgb(170, 170, 175)),
        ),
        mass=0.12,
        rgba=rgb(70, 70, 75),
        source="TV remote control, 180 mm x 50 mm x 22 mm, with buttons",
    ),
    ObjectClass(
        name="stapler",
        set="world",
        parts=(
            Part("box", (0.075, 0.019, 0.006), (0.0, 0.0, 0.006), rgba=rgb(35, 35, 38)),
            Part("box", (0.06, 0.018, 0.018), (-0.005, 0.0, 0.03)),
            Part("cylinder", (0.018, 0.018), (0.055, 0.0, 0.03)),
            Part("cylinder", (0.014, 0.019), (-0.06, 0.0, 0.026), lying(90), rgba=rgb(35, 35, 38)),
        ),
        mass=0.3,
        rgba=rgb(165, 170, 180),
        source="Desk stapler, 150 mm x 38 mm x 48 mm, black base and hinge",
    ),
    ObjectClass(
        name="glasses_case",
        set="world",
        parts=(
            Part("box", (0.05, 0.03, 0.0175), (0.0, 0.0, 0.0175)),
            Part("cylinder", (0.03, 0.0175), (0.05, 0.0, 0.0175)),
            Part("cylinder", (0.03, 0.0175), (-0.05, 0.0, 0.0175)),
            Part("ellipsoid", (0.072, 0.026, 0.006), (0.0, 0.0, 0.035)),
        ),
        mass=0.08,
        rgba=rgb(30, 120, 110),
        source="Hard glasses case, 160 mm x 60 mm x 40 mm, rounded ends and lid",
    ),
    ObjectClass(
        name="rubber_duck",
        set="world",
        parts=(
            Part("ellipsoid", (0.045, 0.033, 0.028), (-0.001, 0.0, 0.03)),
            Part("cylinder", (0.025, 0.005), (-0.001, 0.0, 0.005)),
            Part("sphere", (0.022,), (0.025, 0.0, 0.066)),
            Part("ellipsoid", (0.013, 0.011, 0.005), (0.051, 0.0, 0.062), rgba=rgb(245, 120, 20)),
            Part("ellipsoid", (0.014, 0.014, 0.01), (-0.045, 0.0, 0.042)),
        ),
        mass=0.05,
        rgba=rgb(255, 205, 0),
        source="Rubber duck, about 125 mm x 66 mm x 88 mm, orange beak",
    ),
)
