# zenav certs (zenav/certs.py: CertsConfig): the keys of a robot/laptop split.
out: certs            # git-ignored; the Zenoh configs read $ZENAV_CERTS, else this folder
days: 365             # validity
key_size: 2048        # RSA bits
ca_name: zenav-ca
identities: [robot, laptop]   # common names: the robot's access-control list names these
hosts: [localhost, 127.0.0.1] # the robot certificate's names; add yours: zenav certs --host
