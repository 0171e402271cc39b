"""What pyproject.toml cannot say: the packages, with the top-level `models/`
folder (object catalogue, package.xml, the assistive hand's SDFormat) shipped
inside the wheel as the data package `igrip_drake._models`.

setuptools' TOML configuration takes either a package search or an explicit
list, and a folder mapped from outside the package tree (`package-dir`) needs
the list; here the search finds the code and the data folders
(`app/scenarios/`) and the mapping adds `models/`. In a checkout, ModelsDir()
reads `models/` itself.
"""

from setuptools import find_namespace_packages, setup

setup(
    packages=[
        *find_namespace_packages(include=["igrip_drake*"], exclude=["*__pycache__"]),
        "igrip_drake._models",
    ],
    package_dir={"igrip_drake._models": "models"},
    package_data={
        "igrip_drake.app.scenarios": ["*.yaml"],
        "igrip_drake._models": ["*.xml", "*.yaml", "*.sdf"],
    },
)
