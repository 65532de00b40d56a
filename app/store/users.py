"""Accounts: create, find, change (an admin's), authenticate."""

from __future__ import annotations

from sqlalchemy import select
from sqlalchemy.orm import Session

from app.core.errors import Conflict, InvalidInput, NotFound
from app.core.passwords import password_problem
from app.core.security import hash_password, verify_password
from app.models.users import UserCreate, UserPublic, UserUpdate
from app.store.tables import Patient, User

# Verified against when the username is unknown, so a login takes as long either way.
_DUMMY_HASH = hash_password("not-a-real-password")


def to_public(user: User) -> UserPublic:
    return UserPublic.model_validate(
        {"id": user.id, "username": user.username, "role": user.role, "patient_id": user.patient_id,
         "is_admin": user.is_admin, "active": user.active, "must_change_password": user.must_change_password,
         "created_at": user.created_at}
    )  # fmt: skip


def create_user(db: Session, data: UserCreate, must_change_password: bool = False) -> User:
    """A new account; `must_change_password`: its password was made by the server (the first start's)."""
    if db.scalar(select(User).where(User.username == data.username)) is not None:
        raise Conflict(f"username {data.username!r} is taken", field="username")
    if data.patient_id is not None and db.get(Patient, data.patient_id) is None:
        raise InvalidInput(f"patient_id: no patient {data.patient_id}", field="body.patient_id")
    user = User(
        username=data.username,
        password_hash=hash_password(data.password),
        role=data.role,
        patient_id=data.patient_id,
        is_admin=data.is_admin,
        must_change_password=must_change_password,
    )
    db.add(user)
    db.commit()
    return user


def get_user(db: Session, user_id: int) -> User:
    user = db.get(User, user_id)
    if user is None:
        raise NotFound(f"no account {user_id}", field="user_id")
    return user


def update_user(db: Session, user: User, data: UserUpdate, by: User) -> User:
    """An admin's change (deactivate, reactivate, the admin right, a password reset); Conflict for a change that
    would leave no active admin (an admin cannot deactivate or demote themselves) and for a reset of one's own
    password (that needs the current one: PUT /api/users/me/password). A reset password must be changed at the
    next login; tokens issued before stop working (the password's stamp changed)."""
    if user.id == by.id and (data.active is False or data.is_admin is False):
        raise Conflict("you cannot deactivate your own account or take your own admin right", field="user_id")
    if user.id == by.id and data.password is not None:
        raise Conflict("change your own password with your current one, at PUT /api/users/me/password",
                       field="user_id")  # fmt: skip
    if data.is_admin and user.role != "clinician":
        raise InvalidInput("is_admin: only a clinician account may have the admin right", field="body.is_admin")
    if data.password is not None:
        problem = password_problem(data.password, user.username)
        if problem:
            raise InvalidInput(f"password: {problem}", field="body.password")
        user.password_hash = hash_password(data.password)
        user.must_change_password = True
    if data.active is not None:
        user.active = data.active
    if data.is_admin is not None:
        user.is_admin = data.is_admin
    db.commit()
    return user


def list_users(db: Session) -> list[User]:
    return list(db.scalars(select(User).order_by(User.id)))


def authenticate(db: Session, username: str, password: str) -> User | None:
    user = db.scalar(select(User).where(User.username == username, User.active.is_(True)))
    if user is None:
        verify_password(password, _DUMMY_HASH)
        return None
    return user if verify_password(password, user.password_hash) else None


def count_users(db: Session) -> int:
    return len(list(db.scalars(select(User.id))))
