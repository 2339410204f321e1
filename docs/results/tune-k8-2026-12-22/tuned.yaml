mlp-mappo:
- actor_lr=0.001
- critic_lr=0.0005
- anneal_lr=true
- entropy_start=0.01
- entropy_end=0.001
- epochs=10
- minibatch=512
- gae_lambda=0.95
- huber_delta=2
tag-mappo:
- actor_lr=0.001
- critic_lr=0.0005
- anneal_lr=true
- entropy_start=0.01
- entropy_end=0.001
- epochs=10
- minibatch=512
- gae_lambda=0.95
- huber_delta=2
