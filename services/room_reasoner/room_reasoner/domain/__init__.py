"""What the reasoner computes, free of torch and HTTP: the paper's equations
(`equations`), the room-classifier interface (`classifier`), the reasoner over it
(`reasoner`), prompts, labels, the knowledge base and the request/response models."""
