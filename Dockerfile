# The INFANTE stack in a container, on the same set-up path CI tests (scripts/setup.sh).
# Build: docker build -t infante .    Run the main job: docker run --rm -v "$PWD/out:/infante/out" infante
# Two stages: the compiler is needed only to build the interfaces; the image that runs has none.

FROM python:3.11.7-slim-bookworm AS build
# A C/C++ compiler and make for the interface build (rosidl generates C code).
RUN apt-get update \
    && apt-get install -y --no-install-recommends g++=4:12.2.0-3 make=4.3-4.1 \
    && rm -rf /var/lib/apt/lists/*
ENV PIP_NO_CACHE_DIR=1 PIP_DISABLE_PIP_VERSION_CHECK=1
WORKDIR /infante
# The pinned packages first, in a layer of their own: a source edit does not reinstall them.
COPY requirements.lock requirements-sci.txt ./
COPY scripts/setup.sh scripts/check_prerequisites.sh scripts/
RUN INFANTE_SETUP_STAGE=packages bash scripts/setup.sh
# Then the sources, and the workspace build (the packages' stamp matches: only colcon runs).
COPY . .
RUN bash scripts/setup.sh

FROM python:3.11.7-slim-bookworm
ENV ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST PIP_NO_CACHE_DIR=1
# A user of its own (uid 1000, as a typical host user), so that a bind-mounted out/ is not root's.
RUN useradd --create-home --uid 1000 infante
WORKDIR /infante
COPY --from=build --chown=1000:1000 /infante /infante
USER 1000
CMD ["bash", "-c", "source scripts/env.sh && python scripts/run_mission.py --scenario circle_depth --controller both --out out/demo"]
