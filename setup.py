"""Builds tagenv's C++ module (tagenv._core) with CMake for pip and build.

Everything else is in pyproject.toml.  The module is the CMake target
`tagenv` of this repository configured with TAG_PYTHON_ONLY=ON (only the
simulator library and the pybind11 module: Eigen, yaml-cpp, nlohmann-json
and pybind11 from Debian 12), for the interpreter that runs the build.
"""
import glob
import os
import shutil
import subprocess
import sys

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

ROOT = os.path.dirname(os.path.abspath(__file__))


class CMakeBuild(build_ext):
    def build_extension(self, ext):
        build = os.path.abspath(os.path.join(self.build_temp, "cmake"))
        os.makedirs(build, exist_ok=True)
        if not os.path.exists(os.path.join(build, "CMakeCache.txt")):
            subprocess.check_call(["cmake", "-S", ROOT, "-B", build, "-DCMAKE_BUILD_TYPE=Release",
                                   "-DTAG_PYTHON_ONLY=ON", f"-DPYTHON_EXECUTABLE={sys.executable}"]
                                  + (["-G", "Ninja"] if shutil.which("ninja") else []))
        subprocess.check_call(["cmake", "--build", build, "--target", "tagenv", "-j",
                               str(os.cpu_count() or 2)])
        built = glob.glob(os.path.join(build, "python", "tagenv", "_core*.so"))
        if len(built) != 1:
            raise RuntimeError(f"the CMake build made {built or 'no'} tagenv._core module")
        target = self.get_ext_fullpath(ext.name)
        os.makedirs(os.path.dirname(target), exist_ok=True)
        if os.path.exists(target):  # never ship a module of an earlier build
            os.remove(target)
        shutil.copyfile(built[0], target)
        # The learners' presets beside the module (tagenv.learner_settings).
        shutil.copyfile(os.path.join(build, "python", "tagenv", "presets.yaml"),
                        os.path.join(os.path.dirname(target), "presets.yaml"))


# setuptools' own folders under build/pip (build/ is the CMake build's:
# both stay out of git).
os.makedirs(os.path.join(ROOT, "build", "pip"), exist_ok=True)
setup(ext_modules=[Extension("tagenv._core", sources=[])], cmdclass={"build_ext": CMakeBuild},
      options={"build": {"build_base": "build/pip"}, "egg_info": {"egg_base": "build/pip"}})
