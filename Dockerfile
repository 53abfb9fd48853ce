# The INFANTE stack in a container, on the same set-up path CI tests (`make setup`).
# Build: docker build -t infante .    Run the main job: docker run --rm -v "$PWD/out:/infante/out" infante
FROM python:3.11.7-slim-bookworm

# A C/C++ compiler and make for the interface build (rosidl generates C code).
RUN apt-get update \
    && apt-get install -y --no-install-recommends g++=4:12.2.0-3 make=4.3-4.1 \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /infante
COPY . .
# Never copy a host venv or build tree (see .dockerignore); set up inside the image.
RUN make setup

ENV ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
CMD ["make", "demo"]
