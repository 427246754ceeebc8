# Made by `dic manifests --config deploy/system.yaml --out deploy`; change deploy/system.yaml and run it again
# (tests/launch/test_container_manifests.py checks that the files here are current).
services:
  router:
    image: localhost/dic:0.1.0
    command: [router, --listen, 'tcp/0.0.0.0:7447']
    restart: on-failure
    ports: ['127.0.0.1:7447:7447']
  orchestrator:
    image: localhost/dic:0.1.0
    command: [orchestrator, --config, /etc/dic/system.yaml]
    restart: on-failure
    depends_on: [router]
    environment:
      DIC_CONNECT: tcp/router:7447
    volumes: ['./system.yaml:/etc/dic/system.yaml:ro']
  plant:
    image: localhost/dic:0.1.0
    command: [plant]
    restart: on-failure
    depends_on: [orchestrator]
    environment:
      DIC_CONNECT: tcp/router:7447
  agent0:
    image: localhost/dic:0.1.0
    command: [agent, --joint, '0']
    restart: on-failure
    depends_on: [orchestrator]
    environment:
      DIC_CONNECT: tcp/router:7447
  agent1:
    image: localhost/dic:0.1.0
    command: [agent, --joint, '1']
    restart: on-failure
    depends_on: [orchestrator]
    environment:
      DIC_CONNECT: tcp/router:7447
  agent2:
    image: localhost/dic:0.1.0
    command: [agent, --joint, '2']
    restart: on-failure
    depends_on: [orchestrator]
    environment:
      DIC_CONNECT: tcp/router:7447
